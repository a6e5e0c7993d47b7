"""The wire contract: Zenoh keys and ROS 2 CDR payloads, as zenoh-bridge-ros2dds carries them.

``keys.key(arm, topic)`` builds every key; ``codec`` encodes and decodes the messages (pure, no
I/O, raising only :class:`DecodeError` on bad bytes); ``session`` builds Zenoh configurations from
``--connect/--listen/--config``; ``counters`` counts dropped messages.
"""

from wary.controller.wire.errors import DecodeError

__all__ = ["DecodeError"]
