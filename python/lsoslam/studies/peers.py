"""Public FastSLAM implementations timed beside lsoslam: ``lsoslam bench --peers``.

Each peer is a program built outside the project tree by a script in
``benchmarks/thirdparty/`` from the sources and commit that script names (under
``$LSOSLAM_THIRDPARTY``, default ``/tmp/thirdparty``). The benchmark runs each built peer on
the configuration it shares with ``--preset bailey`` (Bailey's ``configfile.m``, two loops,
known association), as a whole process with its output discarded, and prints its time next to
lsoslam's row of the same algorithm and particle count with the ratio. A peer that is not
built, or that cannot run a particle count, gets a row that says so.

FasterSLAM draws its noise uniformly on [-1, 1] times the Cholesky factor of the covariance,
a standard deviation of sigma / sqrt(3), not Gaussian noise of deviation sigma; the table
therefore also times lsoslam with that deviation (simulated controls and measurements, and
the filter's own control draws).
"""

from __future__ import annotations

import math
import os
import statistics
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .. import algorithms as registry
from .report import SPREAD_LIMIT

#: Where the build scripts put the peers unless ``LSOSLAM_THIRDPARTY`` says otherwise.
DEFAULT_ROOT = "/tmp/thirdparty"


@dataclass(frozen=True)
class Peer:
    """A third-party program and how to run it on the shared configuration."""

    name: str
    #: Repository and commit, as the build script names them.
    source: str
    #: lsoslam algorithms its rows sit beside; the first is the peer's own algorithm.
    beside: tuple[str, ...]
    algorithm: str
    build_script: str
    #: The program and the folder it runs in, relative to the third-party root.
    binary: str
    workdir: str
    #: The command line for N particles, or None when the program cannot run N.
    argv: Callable[[str, int], list[str] | None]
    #: What the table says when ``argv`` gives None.
    unsupported: str
    notes: tuple[str, ...]


def _fasterslam_argv(binary: str, n: int) -> list[str]:
    # main.cpp: map file, 1 = the optimised ("active") routine, the particle count.
    return [binary, "input_data/example_webmap.mat", "1", str(n)]


def _romeov_argv(binary: str, n: int) -> list[str] | None:
    # NPARTICLES = 100 is compiled into core/configfile.cpp; main.cpp takes only the map.
    return [binary, "cpp/core/example_webmap.mat"] if n == 100 else None


PEERS: tuple[Peer, ...] = (
    Peer(
        name="FasterSLAM",
        source="RomeoV/FasterSLAM @ 5c56791",
        beside=("fastslam1", "fastslam2"),
        algorithm="FastSLAM 1.0",
        build_script="benchmarks/thirdparty/build_fasterslam.sh",
        binary="fasterslam-5c56791/build/fastslam1/FasterSlamExe",
        workdir="fasterslam-5c56791/src",
        argv=_fasterslam_argv,
        unsupported="",
        notes=(
            "noise uniform on [-1, 1] times the Cholesky factor: deviation sigma/sqrt(3) "
            "(the 'noise sigma/sqrt3' rows give lsoslam the same)",
            "resamples below Neff = 75 whatever N (NEFFECTIVE is fixed when NPARTICLES is "
            "still 100); lsoslam below 0.75 N",
            "its time is the whole process: start, reading the map (4 decimals), the run",
        ),
    ),
    Peer(
        name="RomeoV/FastSLAM",
        source="RomeoV/FastSLAM @ 2d9e37e",
        beside=("fastslam2",),
        algorithm="FastSLAM 2.0",
        build_script="benchmarks/thirdparty/build_romeov_fastslam.sh",
        binary="romeov-fastslam-2d9e37e/build/cpp/fastslam2/fastslam2_simulation",
        workdir="romeov-fastslam-2d9e37e/src",
        argv=_romeov_argv,
        unsupported="runs 100 particles only",
        notes=(
            "its pi_to_pi wraps only outside +-2 pi, so its two loops are 21,108 steps, "
            "not 17,382; its weights are NaN from step 3,645",
            "its time is the whole process, printing every particle at the end (discarded)",
        ),
    ),
)


def root() -> Path:
    """The folder the build scripts build the peers in."""
    return Path(os.environ.get("LSOSLAM_THIRDPARTY") or DEFAULT_ROOT)


def binary(peer: Peer, where: Path | None = None) -> Path | None:
    """The peer's built program, or None when it is not built."""
    path = (where or root()) / peer.binary
    return path if path.is_file() and os.access(path, os.X_OK) else None


def time_peer(peer: Peer, n: int, repeats: int = 3, max_seconds: float = 30.0, where: Path | None = None) -> dict:
    """Runs of the peer at ``n`` particles: ``status`` (``"ok"``, ``"not built"``, the
    peer's ``unsupported`` text or ``"failed: ..."``) and the wall times of whole runs."""
    where = where or root()
    program = binary(peer, where)
    if program is None:
        return {"status": "not built", "times": []}
    argv = peer.argv(str(program), n)
    if argv is None:
        return {"status": peer.unsupported, "times": []}
    times: list[float] = []
    for _ in range(repeats):
        start = time.perf_counter()
        try:
            done = subprocess.run(argv, cwd=where / peer.workdir, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  timeout=max(60.0, 20 * max_seconds), check=False)
        except (OSError, subprocess.TimeoutExpired) as e:
            return {"status": f"failed: {type(e).__name__}", "times": times}
        elapsed = time.perf_counter() - start
        if done.returncode != 0:
            return {"status": f"failed: exit {done.returncode}", "times": times}
        times.append(elapsed)
        if elapsed > max_seconds:
            break
    return {"status": "ok", "times": times}


def _time_equal_noise(name: str, n: int, loops: int, repeats: int, seed: int, max_seconds: float) -> list[float]:
    """lsoslam on the bailey preset with FasterSLAM's noise deviations, sigma / sqrt(3): the
    simulated controls and measurements and the filter's control draws; the filter's
    measurement model keeps sigma, as FasterSLAM's R does. Meant for a fresh process."""
    from ..simulator import Simulator

    base = Simulator(preset="bailey").config
    motion = [s / math.sqrt(3.0) for s in base["motion_noise"]]
    sensor = [s / math.sqrt(3.0) for s in base["observation_noise"]]
    log = Simulator(preset="bailey", seed=seed, loops=loops, motion_noise=motion, observation_noise=sensor).run()
    slam = registry.get(name).make(n, seed, n_threads=1, motion_noise=motion,
                                   observation_noise=base["observation_noise"])
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        slam.run(log)
        times.append(time.perf_counter() - start)
        if times[-1] > max_seconds:
            break
    return times


def compare(rows: Sequence[dict], repeats: int = 3, max_seconds: float = 30.0, loops: int = 2, seed: int = 1,
            isolate: bool = True, equal_noise: bool = True, where: Path | None = None) -> list[dict]:
    """The peer rows beside lsoslam's one-thread rows (``run_benchmark``'s, preset bailey).

    Returns
    -------
    list of dict
        Per (lsoslam row, peer that sits beside its algorithm): ``algorithm``, ``particles``,
        ``variant`` (``""``, or ``"noise sigma/sqrt3"`` for the equal-deviation timing),
        lsoslam's ``time_s`` and ``best_s``, ``peer``, ``peer_algorithm``, ``status``,
        ``peer_time_s``, ``peer_best_s`` and the ``ratio`` of medians (lsoslam / peer), or
        None where the peer gave no time.
    """
    cache: dict[tuple[str, int], dict] = {}
    out = []
    for row in rows:
        if row["threads"] != 1:
            continue
        name = registry.resolve(row["algorithm"])
        for peer in PEERS:
            if name not in peer.beside:
                continue
            key = (peer.name, row["particles"])
            if key not in cache:
                cache[key] = time_peer(peer, row["particles"], repeats, max_seconds, where)
            timed = cache[key]
            variants = [("", row["time_s"], row["best_s"])]
            if equal_noise and peer.name == "FasterSLAM" and name == peer.beside[0] and timed["times"]:
                times = _run_isolated(_time_equal_noise, isolate, name, row["particles"], loops, repeats, seed,
                                      max_seconds)
                variants.append(("noise sigma/sqrt3", statistics.median(times), min(times)))
            for variant, med, best in variants:
                peer_med = statistics.median(timed["times"]) if timed["times"] else None
                out.append({
                    "algorithm": row["algorithm"], "particles": row["particles"], "variant": variant,
                    "time_s": med, "best_s": best, "peer": peer.name, "peer_source": peer.source,
                    "peer_algorithm": peer.algorithm, "status": timed["status"], "peer_time_s": peer_med,
                    "peer_best_s": min(timed["times"]) if timed["times"] else None,
                    "ratio": None if peer_med is None else med / peer_med,
                })
    return out


def _run_isolated(fn, isolate: bool, *args):
    if not isolate:
        return fn(*args)
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def format_peers(rows: Sequence[dict]) -> str:
    """The peer rows as an aligned table, then each peer's notes and how to build it."""
    head = (f"{'lsoslam':<34} {'particles':>9} {'median s':>9} {'best s':>8}   {'peer':<34} "
            f"{'median s':>9} {'best s':>8} {'lsoslam/peer':>12}")
    lines = [head, "-" * len(head)]
    for r in rows:
        label = registry.label(r["algorithm"]) + (f", {r['variant']}" if r["variant"] else "")
        peer = f"{r['peer']} ({r['peer_algorithm']})"
        left = f"{label:<34} {r['particles']:>9} {r['time_s']:>9.4f} {r['best_s']:>8.4f}   {peer:<34} "
        if r["peer_time_s"] is None:
            status = "peer not built" if r["status"] == "not built" else r["status"]
            lines.append(left + status)
        else:
            lines.append(left + f"{r['peer_time_s']:>9.4f} {r['peer_best_s']:>8.4f} {r['ratio']:>11.2f}x")
    # A peer's runs are shared by the lsoslam rows beside it: one entry per peer and N.
    wide = {(r["peer"], r["particles"]): r["peer_time_s"] / r["peer_best_s"] for r in rows
            if r["peer_time_s"] is not None and r["peer_time_s"] > SPREAD_LIMIT * r["peer_best_s"] > 0}
    if wide:
        named = ", ".join(f"{peer} N={n}: {spread:.2f}x" for (peer, n), spread in wide.items())
        lines.append(f"warning: a peer's median is more than {SPREAD_LIMIT:.2f}x its best ({named}): the machine's "
                     "speed changed while it ran, so the ratios beside it are not reliable.")
    shown = {r["peer"] for r in rows}
    for peer in PEERS:
        if peer.name not in shown:
            continue
        lines.append(f"{peer.name} ({peer.source}, built by {peer.build_script}):")
        lines.extend(f"  - {note}" for note in peer.notes)
    if any(r["status"] == "not built" for r in rows):
        lines.append(f"(peers are looked for under {root()}; set LSOSLAM_THIRDPARTY to build and look elsewhere)")
    return "\n".join(lines)
