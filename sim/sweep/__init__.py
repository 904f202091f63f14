"""Monte Carlo sweeps and gain tuning over scenario keys.

``autoland sweep`` flies N dispersed copies of a scenario on a pool of worker
processes (or Ray actors), records one row per run in ``DIR/results.parquet``
and reports the statistics and plots in ``DIR/report.html``; ``autoland tune``
searches guidance gains with Optuna, each trial scored on a small sweep.
"""
