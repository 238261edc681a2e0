"""Level-k training: :mod:`~hasim.training.train2d` (JSJ tables, 2D pilots) and
:mod:`~hasim.training.train3d` (NFQ networks, 3D pilots) keep their algorithms;
:mod:`~hasim.training.runner` holds the loop, resume, checkpoints and opponent they share."""
