"""The simulation engine: one compiled kernel (numba) that steps the robots of a batch.

The engine knows nothing of files, plots or the command line: cases go in
(`panc_cli.config.Case`), recorded signals and statuses come out (`simulate.run_batch`).
`kernel` holds the paper's laws and the kernel, `pack` turns cases into its arrays,
`simulate` drives it a chunk of steps at a time.
"""

from panc_cli.engine.loading import load_arraymath

load_arraymath()
