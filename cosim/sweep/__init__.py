"""Sweeps and Monte Carlo: many normal runs of varied scenarios on a Dask cluster (a local one by default).

spec.py parses a sweep file and expands it into runs (pure); worker.py is one
run inside an engine worker; engine.py is the Dask client and local cluster;
results.py writes the table; runner.py is `cosim sweep` end to end.
"""
