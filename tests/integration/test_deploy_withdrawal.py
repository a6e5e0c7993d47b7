"""Withdrawing a key with short-lived certificates (issue 18, finding 6; deploy/README.md,
"Withdrawing a key").

A real ``wary router --config deploy/zenoh/router.json5``; the arm is a session with the shipped
``sim.json5`` publishing ``PSM1/measured_cp``; the "leaked" operator pair has a certificate that
expires a few seconds after the test starts. While it is valid the holder receives the arm's
stream; once it expires the router cuts the link (``close_link_on_expiration``) and nothing more
arrives, and a new session with the expired pair is refused. ``wary certs DIR --renew --name
operator`` (the real command line) makes a new pair that the router admits.
"""

from __future__ import annotations

import time

import pytest
import zenoh
from wary.controller.cli import main
from wary.controller.wire.certs import DEFAULT_NAMES, expires, issue, load_ca, make_dev_certs
from wary.sim.launch import wait_until

from tests.support.deploy_harness import Inbox, client_config, open_in, start_router

pytestmark = pytest.mark.integration

MEASURED_CP = "PSM1/measured_cp"
LIFETIME_S = 6.0


@pytest.mark.slow  # 10 s (a certificate living 6 s): make test-all; issuing and renewing are tests/test_certs.py,
# the routers' admission the deploy tests in make test
def test_an_expired_certificate_is_cut_off_and_a_renewed_one_admitted(tmp_path):
    make_dev_certs(tmp_path / "certs", DEFAULT_NAMES)
    ca = load_ca(tmp_path / "certs" / "ca.crt", tmp_path / "certs" / "ca.key")
    router, port = start_router(tmp_path, "router.json5")
    opened = []
    try:
        ep = f"tls/127.0.0.1:{port}"
        arm = open_in(tmp_path, client_config("sim", tmp_path, ep))
        opened.append(arm)
        issue(ca, tmp_path / "certs", "operator", days=LIFETIME_S / 86400)  # the pair that leaks
        leaked_key = (tmp_path / "certs" / "operator.key").read_bytes()
        deadline = expires(tmp_path / "certs" / "operator.crt").timestamp()
        holder = open_in(tmp_path, client_config("operator", tmp_path, ep))
        opened.append(holder)
        box = Inbox(holder, MEASURED_CP)
        pub = arm.declare_publisher(MEASURED_CP)

        def stream(until: float) -> None:
            while time.time() < until:
                pub.put(b"pose")
                time.sleep(0.02)

        stream(time.time() + 1.0)
        assert len(box) > 0 and time.time() < deadline, "the valid pair received nothing"
        stream(deadline + 1.5)  # the router closes the link when the certificate expires
        after_expiry = len(box)
        stream(time.time() + 2.0)
        assert len(box) == after_expiry, "the expired pair still receives the arm's stream"
        with pytest.raises(zenoh.ZError):
            open_in(tmp_path, client_config("operator", tmp_path, ep)).close()

        assert main(["certs", str(tmp_path / "certs"), "--renew", "--name", "operator"]) == 0
        assert (tmp_path / "certs" / "operator.key").read_bytes() != leaked_key
        assert expires(tmp_path / "certs" / "operator.crt").timestamp() > time.time() + 29 * 86400
        renewed = open_in(tmp_path, client_config("operator", tmp_path, ep))
        opened.append(renewed)
        fresh = Inbox(renewed, MEASURED_CP)

        def arrives() -> bool:
            pub.put(b"pose")
            return len(fresh) > 0

        assert wait_until(arrives, 10.0, period=0.02), "the renewed pair was admitted but receives nothing"
    finally:
        for s in reversed(opened):
            s.close()
        router.cleanup()
