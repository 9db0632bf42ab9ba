"""The simulated seabed: the reef generators, the benchmark suites' generation and statistics, previews.

Grid, map files and the catalogue of shipped maps are :mod:`himos_core.world`.
"""
