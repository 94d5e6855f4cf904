"""bb-usd city --executor ray: on a cluster the test starts, and on the throwaway one bb-usd
starts itself; each bound to 127.0.0.1, every file of theirs inside the test's folders, and no
Ray process left when they stop. Plus the one-line errors without ray or without a cluster."""

import contextlib
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from pxr import Usd

from bb_usd.city_stage import BUILDINGS_DIR, CITY_FILE

from conftest import BB_USD_SCRIPT

pytestmark = pytest.mark.slow  # out of `make test-fast`: see the README

RAY_SCRIPT = BB_USD_SCRIPT.parent / "ray"
PROMPT = "a small stucco cottage with a clay tile roof"
STOP_S = 30


def processes_with(marker: str) -> list[int]:
    """Processes whose environment holds `marker`: every Ray process a run started inherits it."""
    pids = []
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and marker.encode() in (proc / "environ").read_bytes():
                pids.append(int(proc.name))
        except OSError:
            continue  # gone, or not ours to read
    return pids


def wait_gone(marker: str) -> list[int]:
    """The processes still there after STOP_S, killed (by pid) so that a failure leaves none behind."""
    deadline = time.monotonic() + STOP_S
    while (left := processes_with(marker)) and time.monotonic() < deadline:
        time.sleep(0.5)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    return left


def listening_addresses(pids: list[int]) -> set[str]:
    """The local addresses that the processes `pids` listen on over TCP (from /proc/net)."""
    inodes = set()
    for pid in pids:
        with contextlib.suppress(OSError):
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                with contextlib.suppress(OSError):
                    target = os.readlink(fd)
                    if target.startswith("socket:["):
                        inodes.add(target[8:-1])
    addresses = set()
    for table, width in (("tcp", 8), ("tcp6", 32)):
        with contextlib.suppress(OSError):
            for line in Path(f"/proc/net/{table}").read_text().splitlines()[1:]:
                fields = line.split()
                if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                    hex_ip = fields[1].split(":")[0]
                    addresses.add(
                        socket.inet_ntop(socket.AF_INET, bytes.fromhex(hex_ip)[::-1])
                        if width == 8
                        else socket.inet_ntop(
                            socket.AF_INET6, b"".join(bytes.fromhex(hex_ip[i : i + 8])[::-1] for i in range(0, 32, 8))
                        )
                    )
    return addresses


LOOPBACK = {"127.0.0.1", "::ffff:127.0.0.1", "::1"}

ACTORS_PROBE = """
import json, sys
import ray
ray.init(address=sys.argv[1], logging_level="ERROR")
print(json.dumps(sorted(a["ActorClassName"] for a in ray._private.state.actors().values())))
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def short_tmp():
    """Ray's unix sockets live in its temp folder, and a socket path has ~107 characters at most:
    pytest's tmp_path is too long for it."""
    path = Path(tempfile.mkdtemp(prefix="bbray-", dir="/tmp"))
    yield path
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture
def cluster(tmp_path, short_tmp):
    """A head node on 127.0.0.1 (`ray start --block`, stopped by its pid: `ray stop` would stop
    every Ray on the machine), HOME in the test's folder and the auth token in the environment
    (else Ray keeps it in ~/.ray): (address, environment)."""
    home = tmp_path / "cluster-home"
    home.mkdir()
    env = {
        **os.environ,
        "HOME": str(home),
        "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
        "RAY_AUTH_TOKEN": secrets.token_hex(32),
    }
    env.pop("RAY_ADDRESS", None)
    port = free_port()
    log = tmp_path / "ray-start.log"
    with log.open("w") as sink:
        head = subprocess.Popen(
            [
                str(RAY_SCRIPT),
                "start",
                "--head",
                "--block",
                "--node-ip-address",
                "127.0.0.1",
                "--port",
                str(port),
                "--num-cpus",
                "2",
                "--include-dashboard",
                "false",
                "--disable-usage-stats",
                "--temp-dir",
                str(short_tmp / "ray"),
            ],
            env=env,
            stdout=sink,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    started = short_tmp / "ray" / "ray_current_cluster"
    deadline = time.monotonic() + 60
    while not started.is_file() and head.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    try:
        assert started.is_file(), log.read_text()
        yield f"127.0.0.1:{port}", env
    finally:
        head.send_signal(signal.SIGTERM)
        with contextlib.suppress(subprocess.TimeoutExpired):
            head.wait(timeout=STOP_S)
        assert wait_gone(f"HOME={home}\0") == []
    assert list(home.iterdir()) == []


def city(count: int, out: Path, *args: str, env: dict, cwd: Path) -> subprocess.CompletedProcess:
    prompts = out.parent / "prompts.txt"
    prompts.write_text(PROMPT + "\n")
    return subprocess.run(
        [
            str(BB_USD_SCRIPT),
            "city",
            str(count),
            "--out",
            str(out),
            "--prompts",
            str(prompts),
            "--executor",
            "ray",
            "--layout-source",
            "procedural",
            "--no-bake",
            *args,
        ],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=300,
    )


def test_a_city_on_a_running_ray_cluster_then_its_rerun(tmp_path, cluster, bb_usd):
    address, env = cluster
    out = tmp_path / "city"
    run = city(3, out, "--workers", "2", "--ray-address", address, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "3 built now" in run.stdout and "0 failed" in run.stdout
    buildings = out / BUILDINGS_DIR
    assert sorted(p.name for p in buildings.iterdir()) == ["B_0000", "B_0001", "B_0002"]
    assert all((p / "building.usda").is_file() and (p / "layout.json").is_file() for p in buildings.iterdir())
    assert bb_usd("validate", "--max-combinations", "1", buildings / "B_0001").returncode == 0
    stage = Usd.Stage.Open(str(out / CITY_FILE), Usd.Stage.LoadNone)
    children = stage.GetDefaultPrim().GetAllChildren()  # unloaded payloads, so not GetChildren()
    assert [p.GetName() for p in children] == ["B_0000", "B_0001", "B_0002"]
    assert all(p.GetTypeName() == "BBBuilding" and p.HasAuthoredPayloads() for p in children)

    # The buildings were made on this cluster's actors, not by a silent fall back to the pool.
    probe = subprocess.run(
        [str(RAY_SCRIPT.parent / "python"), "-c", ACTORS_PROBE, address],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert probe.returncode == 0, probe.stderr
    assert json.loads(probe.stdout.strip().splitlines()[-1]).count("_RayBuilder") == 2
    listening = listening_addresses(processes_with(f"HOME={env['HOME']}\0"))
    assert listening and listening <= LOOPBACK, listening

    again = city(3, out, "--ray-address", address, env=env, cwd=tmp_path)
    assert again.returncode == 0 and "0 built now, 3 already there" in again.stdout, again.stderr


def test_without_an_address_a_throwaway_cluster_leaves_nothing_behind(tmp_path, short_tmp):
    """Its files in a folder under RAY_TMPDIR that it removes, nothing in HOME, no process left.
    Run from the source tree: the workers must still import the installed bb_usd (Ray puts the
    driver's working directory on their sys.path)."""
    home = tmp_path / "home"
    home.mkdir()
    env = {**os.environ, "HOME": str(home), "RAY_TMPDIR": str(short_tmp)}
    env.pop("RAY_ADDRESS", None)
    out = tmp_path / "city"
    marker = f"HOME={home}\0"
    with ThreadPoolExecutor(1) as pool:
        running = pool.submit(city, 1, out, env=env, cwd=Path(__file__).parents[2])
        seen: set[str] = set()
        while not running.done():  # while the cluster is up, it must listen on loopback only
            seen |= listening_addresses(processes_with(marker))
            time.sleep(0.2)
        run = running.result()
    assert run.returncode == 0, run.stderr
    assert seen and seen <= LOOPBACK, seen
    assert "1 built now" in run.stdout and "0 failed" in run.stdout
    assert (out / BUILDINGS_DIR / "B_0000" / "building.usda").is_file()
    assert wait_gone(f"HOME={home}\0") == []
    assert list(home.iterdir()) == [] and list(short_tmp.iterdir()) == []


def test_without_ray_installed_it_says_how_to_install_it(tmp_path):
    # sys.modules["ray"] = None is how Python marks a module that can't be imported
    (tmp_path / "sitecustomize.py").write_text("import sys\nsys.modules['ray'] = None\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    run = subprocess.run(
        [str(BB_USD_SCRIPT), "city", "1", "--out", str(tmp_path / "city"), "--executor", "ray"],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert run.returncode == 2
    assert run.stderr.splitlines() == [
        ("bb-usd: error: --executor ray: ray is not installed; pip install 'bb-usd[ray]'")
    ]


def test_a_cluster_that_is_not_there_is_a_one_line_error(tmp_path):
    out = tmp_path / "city"
    run = city(1, out, "--ray-address", f"127.0.0.1:{free_port()}", env=dict(os.environ), cwd=tmp_path)
    assert run.returncode == 1
    [line] = run.stderr.splitlines()
    assert line.startswith("bb-usd: error: --ray-address: cannot reach a Ray cluster at 127.0.0.1:")
