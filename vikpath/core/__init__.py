"""The bottom layer: what every other layer shares and nothing of vikpath's
own it needs. The error users see (:mod:`.errors`), the checks of numbers
(:mod:`.numbers`) and of arrays (:mod:`.arrays`: an occupancy map, P, a
visibility mask), the defaults (:mod:`.defaults`), the memory estimate and
what the machine has (:mod:`.memory`), and the version (:mod:`.version`)."""
