"""Environment defaults for every DDS participant HIMoS starts.

Discovery is confined to this host unless the user has chosen otherwise: simulation and tests
must not multicast onto a vehicle or lab network, and a deployed vehicle sets its own value.
"""
from __future__ import annotations

import os

DISCOVERY_DEFAULTS = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def apply_discovery_defaults(env: dict | None = None) -> dict:
    """Set the discovery defaults in ``env`` (default: os.environ) where unset; return it."""
    env = os.environ if env is None else env
    for key, value in DISCOVERY_DEFAULTS.items():
        env.setdefault(key, value)
    return env
