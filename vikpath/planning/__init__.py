"""Planning on a map: :class:`~.planner.Planner` (the per-map work once,
then queries), :func:`~.api.plan` and :func:`~.api.plan_many` (the public
one-call forms), the chunk engine that runs many queries on every core
(:mod:`.chunks`), what a query returns (:mod:`.result`), and smoothing
(:mod:`.smoothing`)."""
