"""`wary view`: a live Foxglove view of the arm and the controller, and its MCAP log.

A separate process (the controller's loop stays untouched) that subscribes to the arm's and the
controller's keys and serves the Foxglove WebSocket protocol (``foxglove-sdk``): ``/tf``,
``/wary/scene`` (instrument, obstacles with their class colour, geometry and keep-out zone, the
plan, the nominal, the tip's trail), ``/wary/reward`` (the learned reward field) and
``/wary/status``; optionally the same into an MCAP file.

Modules: :mod:`.entities` (scene entities as plain data), :mod:`.colours`, :mod:`.scene` (what the
view shows, from what it received: pure), :mod:`.reward` (the reward field: numpy),
:mod:`.inputs` (the wire: decoding, drops), :mod:`.foxglove_messages` (entities -> foxglove
messages), :mod:`.mcap_file` (the atomic MCAP file), :mod:`.top_view` (a matplotlib top view of
the same entities), :mod:`.node` (the process), :mod:`.hint` (the line that tells a user how to
open the view; standard library only).

Layer: beside the service and the simulator. It may import the client, planning and the layers
below them (model, obstacles, obstacle classes, geometry, wire, base); never the service, the
simulator, tasks or commands.
"""
