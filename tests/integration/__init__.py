"""Tests that start real processes (simulator, controller, router, recorder) over Zenoh on loopback."""
