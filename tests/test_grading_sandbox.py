"""What the sandbox probe checks from inside, and when `labkit grade` must refuse."""

from __future__ import annotations

import pytest

from labkit.grading import sandbox
from labkit.grading.sandbox import _evaluate, probe

HOST = {"user": 1, "mnt": 2, "pid": 3, "net": 4, "uts": 5, "ipc": 6, "cgroup": 7}
GOOD = {
    "uid": 0,
    "uid_map": "         0 1600000123          1\n",
    "hostname": "labkit-sandbox",
    "ns": {k: v + 100 for k, v in HOST.items()},
    "proc_sys_writable": False,
    "proc_sys_readonly": True,
    "etc": ["group", "hostname", "hosts", "ld.so.cache", "nsswitch.conf", "passwd"],
    "shadow": False,
    "nproc": 256,
    "cap_eff": "0000000000000000",
    "no_new_privs": "1",
    "interfaces": ["lo"],
}
CGROUPS = {"pids": "v1", "memory": "v1", "cpuacct": "v1"}


def _failed(facts, cg=CGROUPS):
    return sorted(f.name for f in _evaluate(facts, HOST, cg) if f.required and not f.ok)


def test_every_guarantee_holds_for_a_good_sandbox():
    assert _failed(GOOD) == []
    assert _failed(GOOD, cg={}) == []  # RLIMIT_NPROC holds for an unprivileged uid


@pytest.mark.parametrize(
    ("change", "guarantee"),
    [
        ({"uid_map": "0 0 4294967295"}, "unprivileged uid"),
        ({"proc_sys_writable": True}, "read-only /proc/sys"),
        ({"proc_sys_readonly": False}, "read-only /proc/sys"),
        ({"shadow": True}, "minimal /etc"),
        ({"etc": [f"f{i}" for i in range(40)]}, "minimal /etc"),
        ({"ns": {**GOOD["ns"], "uts": HOST["uts"]}}, "uts namespace"),
        ({"ns": {**GOOD["ns"], "ipc": HOST["ipc"]}}, "ipc namespace"),
        ({"ns": {**GOOD["ns"], "cgroup": HOST["cgroup"]}}, "cgroup namespace"),
        ({"cap_eff": "000001ffffffffff"}, "no capabilities"),
        ({"interfaces": ["lo", "eth0"]}, "no network"),
    ],
)
def test_a_missing_guarantee_is_named(change, guarantee):
    assert guarantee in _failed({**GOOD, **change})


def test_root_without_a_pids_cgroup_has_no_process_limit():
    """Mapped to host root, RLIMIT_NPROC is not enforced: only pids.max would hold."""
    facts = {**GOOD, "uid_map": "0 0 4294967295"}
    assert "process limit" in _failed(facts, cg={})
    assert "process limit" not in _failed(facts, cg={"pids": "v1"})


@pytest.mark.skipif(not probe().ok, reason=f"sandbox unavailable: {probe().reason}")
def test_this_machine_gives_every_promised_guarantee():
    status = probe()
    assert status.ok and status.reason == ""
    names = {f.name for f in status.features}
    assert {"uts namespace", "ipc namespace", "unprivileged uid", "read-only /proc/sys"} <= names
    assert all(f.ok for f in status.features if f.required)


def test_outer_uid_is_unprivileged():
    uid, gid = sandbox.outer_ids()
    assert uid != 0 and gid != 0
