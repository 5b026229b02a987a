"""``vikpath eval``: the paper's baselines and metrics on a map store.

Read in this order: :mod:`.queries` (one row per query and planner),
:mod:`.runner` (inputs, P, shards, worker processes), :mod:`.aggregate`
(averages and ranks), :mod:`.tables` and :mod:`.paper` (the paper's layout
and numbers), :mod:`.results_file` (CSV/JSON, merging shards) and
:mod:`.command` (the command's glue).
"""
