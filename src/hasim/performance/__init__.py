"""Aircraft performance: what a manned aircraft (:mod:`~hasim.performance.envelope`) and a UAS
(:mod:`~hasim.performance.uas`) can fly. Data from OpenAP (LGPL-3.0, Sun et al.), shipped as a
table in ``hasim/data/performance``."""
