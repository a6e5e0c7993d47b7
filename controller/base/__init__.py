"""The base layer: error types, ``check_*`` array checks, kernel-ready arrays, YAML validation, atomic file writes.

Imports nothing of wary; every other package may import it.
"""
