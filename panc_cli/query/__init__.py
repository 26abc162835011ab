"""Reading a results store for people and programs: selection, tables, diff, formats, layout.

Which cases and metrics (`select`), the tables of runs, cases, metrics, signals and claims
(`tables`) and the diff of two runs (`diff`), their csv and json (`formats`), and their
layout in a terminal (`layout`). `panc query` and `panc claims` (docs/cli.md) call these
modules; so may a script.
"""
