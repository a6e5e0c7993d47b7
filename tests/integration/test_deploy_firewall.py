"""Connection hygiene of the router (issue 18, finding 2; deploy/README.md, "Connections and the firewall").

* The router configurations bound how long an unauthenticated connection stays open: an idle TCP
  connection to the mTLS router is closed when Zenoh's TLS handshake limit (10 s) passes, and a
  connection that finishes TLS with the usrpwd router (no client certificate needed) and then sends
  nothing is closed after ``transport.unicast.accept_timeout`` (2 s). Real routers, raw sockets.
* 200 idle sockets do not keep a new session out for more than :data:`BOUND_S` behind the shipped
  firewall rules: the attack of the finding (200 idle connections from one address, reopened every
  8 s) runs against a real ``wary router`` in a private network namespace with
  ``deploy/firewall/wary-router.nft`` loaded (``tests/support/idle_attack.py``), while a client with
  the shipped ``operator.json5`` opens a session every 0.5 s. Without the rules the same attack
  makes every session from the first reopen on fail after its 10 s open timeout
  (``bench/idle_sockets.py`` runs both); the rules are needed because Zenoh pauses its TLS
  admissions 100 ms per failed handshake, which no router setting changes.
"""

from __future__ import annotations

import json
import socket
import ssl
import subprocess
import sys
import time

import pytest
from wary.controller.wire.certs import DEFAULT_NAMES, make_dev_certs

from tests.support.deploy_harness import ROOT, start_router
from tests.support.idle_attack import namespace_available

pytestmark = pytest.mark.integration

#: The longest a legitimate session may take to open during the attack, behind the firewall (s).
BOUND_S = 3.0
TLS_HANDSHAKE_LIMIT_S = 10.0  # Zenoh 1.x's fixed TLS handshake timeout
ACCEPT_TIMEOUT_S = 2.0  # transport.unicast.accept_timeout in both router configurations


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    root = tmp_path_factory.mktemp("hygiene")
    make_dev_certs(root / "certs", DEFAULT_NAMES)
    (root / "users.txt").write_text("operator:op-pw\n")
    (root / "users.txt").chmod(0o600)
    return root


def closed_after(sock: socket.socket, limit: float) -> float | None:
    """Seconds until the peer closes ``sock`` (EOF or reset), or None if it is still open after ``limit``."""
    start = time.monotonic()
    sock.settimeout(limit)
    try:
        while sock.recv(4096):
            pass
    except TimeoutError:
        return None
    except (ConnectionResetError, ssl.SSLError, OSError):
        pass
    return time.monotonic() - start


def test_unauthenticated_connections_are_closed_within_the_configured_bounds(pki):
    mtls, mtls_port = start_router(pki, "router.json5")
    usrpwd, usrpwd_port = start_router(pki, "router-usrpwd.json5")
    try:
        idle = socket.create_connection(("127.0.0.1", mtls_port))  # no byte sent: not even a ClientHello
        context = ssl.create_default_context(cafile=str(pki / "certs" / "ca.crt"))
        tls = context.wrap_socket(socket.create_connection(("127.0.0.1", usrpwd_port)), server_hostname="localhost")
        tls_closed = closed_after(tls, ACCEPT_TIMEOUT_S + 5.0)  # TLS done, Zenoh's handshake never started
        idle_closed = closed_after(idle, TLS_HANDSHAKE_LIMIT_S + 5.0)
        assert tls_closed is not None, "the usrpwd router kept an idle TLS connection open"
        assert tls_closed >= ACCEPT_TIMEOUT_S - 0.5, tls_closed  # closed by the accept timeout, not at once
        assert idle_closed is not None, "the router kept an idle TCP connection open"
        idle.close()
        tls.close()
        assert mtls.alive() and usrpwd.alive()
    finally:
        mtls.cleanup()
        usrpwd.cleanup()


@pytest.mark.slow  # 21 s (a 20 s attack by construction): make test-all; the router's own bounds are the test above
@pytest.mark.skipif(bool(namespace_available()), reason=namespace_available() or "available")
def test_200_idle_sockets_do_not_block_a_new_session_behind_the_firewall(pki):
    done = subprocess.run(
        ["unshare", "--net", sys.executable, "-m", "tests.support.idle_attack", "--pki", str(pki),
         "--nft", str(ROOT / "deploy" / "firewall" / "wary-router.nft"),
         "--sockets", "200", "--reopen", "8", "--duration", "20", "--every", "0.5"],
        cwd=ROOT, capture_output=True, text=True, timeout=180,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    result = json.loads(done.stdout.strip().splitlines()[-1])
    print(json.dumps(result))
    attempts = result["attempts"]
    assert result["router_alive"]
    assert result["attacker_opened"] > 0, "no idle connection reached the router: the attack did not run"
    assert result["firewall_resets"] > 0, "the firewall reset nothing"
    assert len(attempts) >= 20
    failed = [a for a in attempts if not a["ok"] or a["took_s"] > BOUND_S]
    assert failed == [], failed
