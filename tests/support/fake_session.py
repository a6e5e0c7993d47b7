"""A stand-in for a Zenoh session, for the simulator's node without a network: it records what is declared and put."""

from __future__ import annotations


class FakePub:
    """A publisher: ``put`` appends to ``session.sent[key]``."""

    def __init__(self, session, key):
        self.session, self.key = session, key

    def put(self, payload: bytes) -> None:
        self.session.sent.setdefault(self.key, []).append(payload)

    def undeclare(self) -> None:
        self.session.undeclared.append(self.key)


class FakeSub(FakePub):
    """A subscriber: the test calls ``callback(Sample(...))`` as Zenoh would."""

    def __init__(self, session, key, callback):
        super().__init__(session, key)
        self.callback = callback


class FakeSession:
    """Enough of a Zenoh session for SimNode: records what is declared and put."""

    def __init__(self):
        self.sent: dict[str, list[bytes]] = {}
        self.subs: dict[str, FakeSub] = {}
        self.queryables: dict[str, FakeSub] = {}
        self.undeclared: list[str] = []

    def declare_publisher(self, key, **_kw):
        return FakePub(self, key)

    def declare_subscriber(self, key, callback):
        self.subs[key] = FakeSub(self, key, callback)
        return self.subs[key]

    def declare_queryable(self, key, callback):
        """A queryable: the test calls ``callback(query)`` with an object that has ``key_expr`` and ``reply``."""
        self.queryables[key] = FakeSub(self, key, callback)
        return self.queryables[key]


class Sample:
    """A received sample: ``sample.payload.to_bytes()`` is ``payload``."""

    def __init__(self, payload: bytes):
        self.payload = type("P", (), {"to_bytes": lambda _self: payload})()
