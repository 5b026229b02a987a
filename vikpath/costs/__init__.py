"""Cost maps: the obstacle distance, the geometric P and R(I)
(:mod:`.costmaps`), and what a partly observed map infers (:mod:`.observed`)."""
