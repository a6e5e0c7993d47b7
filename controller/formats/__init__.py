"""The project's data formats as validated in-memory objects: scenes, planes, demonstrations, recordings.

* :mod:`.scene`          scene YAML (start, goal, obstacles, timing, walls, a plane origin);
* :mod:`.plane`          planar scenes in the arm's 3-D base frame;
* :mod:`.default_plane`  where a planar scene lies when nothing says (standard library only);
* :mod:`.demonstrations` demonstration YAML + CSV, and demonstration folders;
* :mod:`.recording`      a stream of ``measured_cp`` samples turned into a demonstration (pure).

Imports the base layer and the wire codec's message types.
"""
