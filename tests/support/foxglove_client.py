"""A Foxglove WebSocket client for the tests (the ``websockets`` library), and protobuf decoding of its messages.

:class:`FoxgloveClient` connects in a thread of its own, offering the subprotocols
``foxglove.sdk.v1`` and ``foxglove.websocket.v1``, records the advertised channels, subscribes to
all of them and keeps every message (channel topic, receive time, payload bytes) up to a bound.
:func:`protobuf_class` builds the message class of a protobuf channel from the schema the server
advertised (a base64 ``FileDescriptorSet``), as the Foxglove app does.
"""

from __future__ import annotations

import asyncio
import base64
import json
import struct
import threading
import time

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01


def protobuf_class(channel: dict):
    """The protobuf message class of an advertised channel (``schemaEncoding`` protobuf)."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))


def protobuf_class_of(schema_name: str, descriptor_set: bytes):
    """The protobuf class of ``schema_name`` from a raw ``FileDescriptorSet`` (an MCAP schema record's data)."""
    return protobuf_class({"schema": base64.b64encode(descriptor_set).decode(), "schemaName": schema_name})


class FoxgloveClient:
    """Connects to ``ws://127.0.0.1:<port>`` in a background thread and subscribes to every channel.

    ``max_messages``: per topic, the most messages kept (the earliest ones).
    """

    def __init__(self, port: int, max_messages: int = 5000):
        self.url = f"ws://127.0.0.1:{port}"
        self.max_messages = max_messages
        self.subprotocol: str | None = None
        self.server_info: dict | None = None
        self.channels: dict[str, dict] = {}  # topic -> advertised channel
        self.messages: dict[str, list[tuple[float, bytes]]] = {}
        self.error: BaseException | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    def start(self) -> FoxgloveClient:
        self._thread.start()
        return self

    async def _main(self) -> None:
        import websockets

        try:
            async with websockets.connect(self.url, subprotocols=list(SUBPROTOCOLS), max_size=None) as ws:
                self.subprotocol = ws.subprotocol
                by_sub: dict[int, str] = {}
                while not self._stop.is_set():
                    try:
                        raw = await asyncio.wait_for(ws.recv(), 0.2)
                    except TimeoutError:
                        continue
                    if isinstance(raw, str):
                        msg = json.loads(raw)
                        if msg.get("op") == "serverInfo":
                            self.server_info = msg
                        elif msg.get("op") == "advertise":
                            subs = []
                            for ch in msg["channels"]:
                                sub_id = len(by_sub) + 1
                                by_sub[sub_id] = ch["topic"]
                                with self._lock:
                                    self.channels[ch["topic"]] = ch
                                subs.append({"id": sub_id, "channelId": ch["id"]})
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        continue
                    if raw[0] != MESSAGE_DATA:
                        continue
                    sub_id, _log_time = struct.unpack_from("<IQ", raw, 1)
                    topic = by_sub.get(sub_id)
                    with self._lock:
                        kept = self.messages.setdefault(topic, [])
                        if len(kept) < self.max_messages:
                            kept.append((time.monotonic(), bytes(raw[13:])))
        except BaseException as exc:  # reported by the test
            self.error = exc

    def count(self, topic: str) -> int:
        with self._lock:
            return len(self.messages.get(topic, ()))

    def received(self, topic: str) -> list[bytes]:
        with self._lock:
            return [p for _, p in self.messages.get(topic, ())]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
