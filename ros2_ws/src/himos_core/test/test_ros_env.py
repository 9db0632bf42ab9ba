"""ROS domain claims (ros_env.claim_domain): no two live claimants on a host share a domain."""
from __future__ import annotations

import subprocess
import sys

from himos_core.ros.env import DOMAIN_RANGE, claim_domain


def test_claims_in_one_process_never_share_a_domain(tmp_path):
    got = [claim_domain(seed=7, lock_dir=str(tmp_path)) for _ in range(5)]
    assert len(set(got)) == 5 and all(d in DOMAIN_RANGE for d in got)
    assert got[0] == DOMAIN_RANGE[7]          # the first free one from the seed's start


def test_a_domain_held_by_another_process_is_skipped_and_freed_when_it_ends(tmp_path):
    code = ("import sys, time; from himos_core.ros.env import claim_domain; "
            f"print(claim_domain(seed=3, lock_dir={str(tmp_path)!r}), flush=True); sys.stdin.read()")
    child = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        held = int(child.stdout.readline())
        assert claim_domain(seed=3, lock_dir=str(tmp_path)) != held
    finally:
        child.communicate("")               # the child exits: the kernel drops its lock
    assert child.returncode == 0
    # The lock files of a process that has ended hold nothing: its domain is free again.
    import fcntl
    with open(tmp_path / "himos-ros-domains" / f"{held}.lock", "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
