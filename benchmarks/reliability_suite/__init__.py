"""The cases of ``benchmarks/reliability_cases.py``: the harness that runs them, and the
cases by kind (each module registers its cases on import, in file order)."""
