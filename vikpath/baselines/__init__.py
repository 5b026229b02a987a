"""The planners the paper compares against, behind one registry.

:mod:`vikpath.baselines.planners` names every planner ``vikpath eval`` runs
(the paper's baselines, VikPath and its ablation variants); each prepares
itself once per map and then answers queries. docs/baselines.md says where
each comes from and which parts are our reconstruction.
"""
