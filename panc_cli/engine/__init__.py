"""The NumPy simulation engine: every array carries a leading batch axis (one row a case).

The engine knows nothing of files, plots or the command line: cases go in
(`panc_cli.config.Case`), recorded signals and statuses come out (`simulate.run_batch`).
"""
