"""The fuzz suite: seeded mutations of every kind of input, run through the command line.

``make fuzz`` runs 500 cases (``python -m tests.fuzz --cases 500``); ``make test`` a small fixed
corpus (tests/fuzz/test_fuzz.py).
"""
