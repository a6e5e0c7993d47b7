"""The one line a user needs to open the live view of a running setup (``wary sim``, ``wary demo`` print it).

Standard library only, so that a command can print it without loading the view.
"""

from __future__ import annotations

from collections.abc import Sequence

DEFAULT_PORT = 8765


def reachable(endpoint: str) -> str:
    """A listening endpoint as another process on this computer connects to it (``0.0.0.0`` -> ``127.0.0.1``)."""
    for wildcard in ("0.0.0.0", "[::]"):
        endpoint = endpoint.replace(f"/{wildcard}:", "/127.0.0.1:" if wildcard == "0.0.0.0" else "/[::1]:")
    return endpoint


def view_hint(connect: Sequence[str] = (), model: str | None = None, config: str | None = None,
              port: int = DEFAULT_PORT, arm: str | None = None) -> str:
    """``live view: wary view --connect EP ... , then Foxglove on ws://localhost:PORT``.

    Parameters
    ----------
    connect: the endpoints the view should connect to (a simulator's listeners, a router).
    model: the model directory the controller runs (the view draws its reward field).
    config: a Zenoh configuration to give instead of endpoints. arm: a non-default arm name.
    """
    parts = ["wary view"]
    parts += [f"--connect {reachable(e)}" for e in connect]
    if config and not connect:
        parts.append(f"--config {config}")
    if arm:
        parts.append(f"--arm {arm}")
    if model:
        parts.append(f"--model {model}")
    if port != DEFAULT_PORT:
        parts.append(f"--port {port}")
    return f"live view: {' '.join(parts)}, then open Foxglove on ws://localhost:{port}"
