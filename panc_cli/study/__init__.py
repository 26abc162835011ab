"""Studies (docs/studies.md): sweep points x Monte Carlo samples, each a world of every case.

`spec` is the experiment file's `study:` section, `draws` the keyed draw of each world,
`expand` the worlds' cases, `world` the world id, and `table` the results file's /study
table that readers use. Nothing is imported here: the table's readers load no config.
"""
