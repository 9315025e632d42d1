"""Speed against error: work-precision sweeps, regularisation sensitivity, executor throughput.

``rheoflow bench`` runs them and writes ``docs/performance.md`` with its CSVs and PNGs; see
:mod:`rheoflow.bench.report`. Every number in that page is measured in the one run that wrote it.
"""
