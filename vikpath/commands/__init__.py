"""What each command does, callable from Python without the command line:
plan on a map spec (:mod:`.plan`) and the query stream (:mod:`.plan_stream`),
probmap, eval, train-baseline, and the user notices of a first start
(:mod:`.startup`). The command line (:mod:`vikpath.cli`) parses, calls these
and formats."""
