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


# ROS domain IDs a process may claim; 0 is left to the user's own ROS tools, and 1..101 keeps
# every participant's ports valid with the default port mapping (REP-2000's 0..101 on Linux).
DOMAIN_RANGE = range(1, 102)
_claimed: list = []   # open lock files: the claim lasts as long as the process


def claim_domain(seed: int | None = None, lock_dir: str | None = None) -> int:
    """A ROS domain ID no other HIMoS mission or test run on this host is using, held until exit.

    Each claim is an exclusive ``flock`` on ``<tmp>/himos-ros-domains/<id>.lock``; the kernel drops
    it when the process ends, however it ends, so a crashed mission never leaks its domain.  IDs
    are tried from a start derived from ``seed`` (default: the pid), so concurrent claims rarely
    contend.  A pid-derived ID alone collided for two missions started at the same time 1 in 100.
    """
    import fcntl
    import tempfile

    folder = os.path.join(lock_dir or tempfile.gettempdir(), "himos-ros-domains")
    os.makedirs(folder, exist_ok=True)
    try:
        os.chmod(folder, 0o1777)   # shared by every user of the host, as the domains are
    except PermissionError:
        pass
    ids = list(DOMAIN_RANGE)
    start = (os.getpid() if seed is None else int(seed)) % len(ids)
    for domain in ids[start:] + ids[:start]:
        path = os.path.join(folder, f"{domain}.lock")
        try:
            fh = open(path, "a")
        except OSError:
            continue
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _claimed.append(fh)
        return domain
    raise RuntimeError(f"no free ROS domain: all of {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1} are claimed "
                       f"(lock files in {folder})")
