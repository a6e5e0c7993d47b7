"""The project's data formats as validated in-memory objects: scenes, planes, demonstrations, recordings.

* :mod:`.scene`          scene YAML (start, goal, obstacles, timing, walls, a plane origin);
* :mod:`.plane`          planar scenes in the arm's 3-D base frame;
* :mod:`.default_plane`  where a planar scene lies when nothing says (standard library only);
* :mod:`.demonstrations` demonstration YAML + CSV, and demonstration folders;
* :mod:`.recording`      a stream of ``measured_cp`` samples turned into a demonstration (pure);
* :mod:`.motions`        a recording cut into motions between rests (pure), with
  :mod:`.motion_options` its parameters (standard library only);
* :mod:`.bags`           rosbag2 recordings (sqlite3, MCAP) read with ``rosbags`` and cut into demonstrations.

Imports the base layer and the wire codec (its message types and decoders).
"""
