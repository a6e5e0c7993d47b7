"""The one error type the wire codec raises on bytes it cannot decode."""

from __future__ import annotations

from wary.controller.base.errors import WaryError


class DecodeError(WaryError, ValueError):
    """A payload that is not a valid CDR message of the expected type.

    Every ``decode_*`` function in :mod:`wary.controller.wire.codec` raises this, and only
    this, on malformed input (truncated, wrong encapsulation, bad UTF-8, non-finite
    numbers where a pose is expected, ...). Receivers drop the message and count it.

    Parameters
    ----------
    message: what was wrong.
    typename: the ROS type that was expected, e.g. ``geometry_msgs/msg/PoseStamped``.
    """

    def __init__(self, message: str, *, typename: str | None = None):
        self.typename = typename
        self.reason = message
        super().__init__(f"{typename}: {message}" if typename else message)
