"""``wary plan``: the closed-loop controller on the model dynamics for a scene, and its figures.

* :mod:`.plan`   a scene + a model -> the closed-loop path, clearances per obstacle;
* :mod:`.field`  the learned reward field of a scene (numpy);
* :mod:`.figure` the paper-style figure of the field, demonstrations and paths (matplotlib).

Imports the MPC, obstacles, model, formats and lower layers; not the service or the IOC.
"""
