"""Level-k training loops: :mod:`hasim.training.train2d` (JSJ tables for the 2D pilots)."""
