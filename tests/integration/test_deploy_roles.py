"""A client's key cannot become the router (issue 18, finding 1).

A rogue ``wary router`` process without access control, listening with a *client* certificate of
the lab's CA (as an attacker who stole ``operator.key`` and spoofed the router's name would run it),
is refused by every shipped client configuration, whether dialled by address or by ``localhost``
(both in the real router's certificate), and ``wary sim --config sim.json5`` pointed at it exits
without serving. The control: the same rogue router holding the router's own certificate is
accepted by each configuration, so the refusal is the certificate's role, not the setup. The
client's ``serverAuth``-less key usage alone is enough (refused with name checking off too), and
the real mTLS router refuses a client that presents the router's (``serverAuth``-only) certificate.
"""

from __future__ import annotations

import json

import pytest
import zenoh
from wary.controller.client.processes import free_tcp_port
from wary.controller.wire.certs import DEFAULT_NAMES, make_dev_certs

from tests.support.deploy_harness import DEPLOY, WaryProcess, client_config, open_in, start_router

pytestmark = pytest.mark.integration

CLIENTS = ("controller", "sim", "operator", "dvrk-bridge")
# the identity each shipped client configuration's certificate is
IDENTITY = {"controller": "controller", "sim": "sim", "operator": "operator", "dvrk-bridge": "dvrk"}


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    root = tmp_path_factory.mktemp("roles")
    make_dev_certs(root / "certs", (*DEFAULT_NAMES, "dvrk"))
    return root


def rogue_router(pki, identity: str) -> tuple[WaryProcess, int]:
    """``wary router`` with ``certs/<identity>.crt`` as its server certificate and no access control."""
    port = free_tcp_port()
    config = pki / f"rogue-{identity}.json5"
    config.write_text(json.dumps({
        "mode": "router",
        "listen": {"endpoints": [f"tls/127.0.0.1:{port}"]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"protocols": ["tls"], "tls": {
            "listen_certificate": f"certs/{identity}.crt", "listen_private_key": f"certs/{identity}.key",
        }}},
    }))
    router = WaryProcess("router", "--config", str(config), cwd=pki).start()
    try:
        router.wait_for(r"wary router: \w+ listening on tls/")
    except BaseException:
        router.cleanup()
        raise
    return router, port


def connects(pki, name: str, endpoint: str, **inserts) -> bool:
    try:
        session = open_in(pki, client_config(name, pki, endpoint, **inserts))
    except zenoh.ZError:
        return False
    session.close()
    return True


# each stolen certificate 3-4 s: the simulator's in make test, the other two in make test-all (the same client code)
@pytest.mark.parametrize("stolen", [pytest.param("operator", marks=pytest.mark.slow),
                                    pytest.param("controller", marks=pytest.mark.slow), "sim"])
def test_a_router_with_a_client_certificate_is_refused_by_every_shipped_client(pki, stolen):
    router, port = rogue_router(pki, stolen)
    try:
        for name in CLIENTS:
            for host in ("127.0.0.1", "localhost"):
                assert not connects(pki, name, f"tls/{host}:{port}"), (stolen, name, host)
            # the key usage alone refuses it, even without the host-name check
            assert not connects(pki, name, f"tls/127.0.0.1:{port}",
                                transport__link__tls__verify_name_on_connect=False), (stolen, name)
        sim = WaryProcess("sim", "--config", str(DEPLOY / "sim.json5"), "--connect", f"tls/localhost:{port}",
                          "--enabled", cwd=pki).start()
        try:
            assert sim.proc.wait(60.0) != 0, sim.log_text()
            assert "cannot open a Zenoh session" in sim.log_text(), sim.log_text()
        finally:
            sim.cleanup()
    finally:
        router.cleanup()


def test_the_same_rogue_setup_with_the_routers_certificate_is_accepted(pki):
    router, port = rogue_router(pki, "router")
    try:
        for name in CLIENTS:
            for host in ("127.0.0.1", "localhost"):
                assert connects(pki, name, f"tls/{host}:{port}"), (name, host)
    finally:
        router.cleanup()


def test_the_mtls_router_refuses_a_client_presenting_the_routers_certificate(pki):
    router, port = start_router(pki, "router.json5")
    try:
        ep = f"tls/127.0.0.1:{port}"
        assert connects(pki, "operator", ep)
        assert not connects(pki, "operator", ep,
                            transport__link__tls__connect_certificate="certs/router.crt",
                            transport__link__tls__connect_private_key="certs/router.key")
    finally:
        router.cleanup()
