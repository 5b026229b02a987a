"""The names of the planners ``vikpath eval`` runs, in the order tables list
them (the paper's column order): a module of its own, so that the command
line's ``--help`` names them without loading the planners (and numba)."""

PLANNER_NAMES = ("astar", "wastar", "jps-safe", "sail", "bbastar", "fdw-astar", "apf-astar", "vikpath",
                 "vikpath-target", "vikpath-geometric", "vikpath-blind", "vikpath-no-proximity",
                 "vikpath-no-smoothing", "improved-astar")
