"""Data preparation: importers for the public map data sets, augmentation,
start–goal tasks and the builders behind ``vikpath prepare``.

One concept per module:

- ``synthetic``: procedurally generated maps (forests, bug traps, gaps, mazes);
- ``components``: connected free regions (a numba BFS);
- ``tasks``: seeded start–goal pairs on one connected free region;
- ``augment``: rotations, mirrors and translations of maps;
- ``neural_astar``, ``mp_original``, ``transpath``, ``movingai``, ``images``:
  one importer per source format;
- ``builders``: the named data sets (mp, bf, tmp, city, game, synthetic);
- ``download``: fetching the public sources where there is a network;
- ``locate``: where a source is looked for when ``--from`` is not given;
- ``inspect``: what a prepared file holds;
- ``progress``: the Rich progress bars of a build.
"""
