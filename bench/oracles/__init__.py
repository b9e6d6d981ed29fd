"""Reference implementations the tests and benchmarks compare the runtime code against.

- :mod:`.nlp`        the MPC's nonconvex problem for SciPy's SLSQP (the optimality reference)
- :mod:`.toyworld`   a point-mass world without SUMO: neighbours at constant speed
- :mod:`.risk_loop`  the risk model as a plain-Python loop (the vectorised kernel's oracle)

Not part of the installed package; the benchmarks import them from ``bench/`` and the tests
through pytest's ``pythonpath`` (pyproject.toml).
"""
