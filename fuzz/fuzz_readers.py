"""Atheris fuzz harness for the dataset readers in ``lsoslam.datasets``.

Input layout (bytes)::

    byte 0      reader:  0 = load_mrclam, 1 = load_freiburg, 2 = load_victoria_park  (mod 3)
    byte 1      bits 0-6: which of the reader's files is replaced (mod the number of files)
                bit 7:    0 = the rest of the input IS the file,
                          1 = the rest drives byte-level edits of the real (base) file
    bytes 2..   payload

The other files of the data set are small base copies (the first ~200 data lines of the real
files in /work/shared/data, or for Victoria Park the first 200 control samples re-saved as .mat)
written once into a temporary folder. The reader is called on that folder; ``ValueError`` is
the documented error for malformed input and must name the replaced file; anything else
(another exception, a crash, a hang) is a finding. The Victoria Park reader no longer calls
``scipy.io.loadmat`` (it has its own bounds-checked MAT reader), so its inputs run in-process
like the others; scipy is only used here to write the base files.

Usage::

    .venv/bin/python fuzz/fuzz_readers.py --make-corpus          # (re)writes fuzz/corpus/*
    .venv/bin/python fuzz/fuzz_readers.py -timeout=10 -max_total_time=600 \
        fuzz/work_corpus fuzz/corpus/mrclam fuzz/corpus/freiburg fuzz/corpus/victoria
    .venv/bin/python fuzz/fuzz_readers.py fuzz/findings/<file>    # replay one input
"""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

import atheris

with atheris.instrument_imports():
    import lsoslam.datasets

import numpy as np
import scipy.io

DATA = Path(os.environ.get("LSOSLAM_DATA", "/work/shared/data"))
HERE = Path(__file__).resolve().parent
N_LINES = 200

READERS = ("mrclam", "freiburg", "victoria")
FILES = {
    "mrclam": (
        "Barcodes.dat",
        "Landmark_Groundtruth.dat",
        "Robot1_Odometry.dat",
        "Robot1_Measurement.dat",
        "Robot1_Groundtruth.dat",
    ),
    "freiburg": ("sensor_data.dat", "world.dat"),
    "victoria": ("VictoriaParkSinSincronizar.mat", "aa3_gpsx.mat"),
}


def _head(path: Path, n: int = N_LINES) -> bytes:
    """The first ``n`` data lines of a text file (comment lines kept, not counted)."""
    out, count = [], 0
    with open(path, "rb") as fh:
        for line in fh:
            out.append(line)
            if not line.lstrip().startswith(b"#") and line.strip():
                count += 1
                if count >= n:
                    break
    return b"".join(out)


def _mat_bytes(d: dict) -> bytes:
    buf = io.BytesIO()
    scipy.io.savemat(buf, d)
    return buf.getvalue()


def base_files() -> dict[str, dict[str, bytes]]:
    """Small, valid versions of every file each reader needs."""
    mr = DATA / "utias_mrclam" / "MRCLAM_Dataset7"
    fr = DATA / "freiburg_slam_course"
    vp = DATA / "victoria_park"
    out = {
        "mrclam": {name: _head(mr / name) for name in FILES["mrclam"]},
        "freiburg": {name: _head(fr / name) for name in FILES["freiburg"]},
    }
    d = scipy.io.loadmat(str(vp / "VictoriaParkSinSincronizar.mat"))
    g = scipy.io.loadmat(str(vp / "aa3_gpsx.mat"))
    k = N_LINES
    t = d["time"][:, :k]
    t_end = float(t[0, -1])
    scans = np.flatnonzero(d["TLsr"][0] <= t_end)
    fixes = np.flatnonzero(g["timeGps"][:, 0] / 1000.0 <= t_end + 5.0)
    zt = np.empty((1, len(scans)), dtype=object)
    for j, s in enumerate(scans):
        zt[0, j] = d["zt"][0, s]
    out["victoria"] = {
        "VictoriaParkSinSincronizar.mat": _mat_bytes(
            {"time": t, "u": d["u"][:, :k], "TLsr": d["TLsr"][:, scans], "zt": zt}
        ),
        "aa3_gpsx.mat": _mat_bytes(
            {"timeGps": g["timeGps"][fixes], "La_m": g["La_m"][fixes], "Lo_m": g["Lo_m"][fixes]}
        ),
    }
    return out


BASE: dict[str, dict[str, bytes]] = {}
FOLDERS: dict[str, Path] = {}


def setup() -> None:
    if (FINDINGS / "signatures.txt").exists():  # findings of earlier (restarted) runs
        SEEN.update((FINDINGS / "signatures.txt").read_text().split())
    BASE.update(base_files())
    root = Path(tempfile.mkdtemp(prefix="lsoslam_fuzz_"))
    for reader, files in BASE.items():
        folder = root / reader
        folder.mkdir()
        for name, content in files.items():
            (folder / name).write_bytes(content)
        FOLDERS[reader] = folder


def _edit(base: bytes, payload: bytes) -> bytes:
    """Apply byte-level edits (overwrite / insert / delete / truncate) driven by ``payload``."""
    fdp = atheris.FuzzedDataProvider(payload)
    buf = bytearray(base)
    for _ in range(fdp.ConsumeIntInRange(1, 8)):
        op = fdp.ConsumeIntInRange(0, 3)
        pos = fdp.ConsumeIntInRange(0, len(buf))
        if op == 0:  # overwrite
            chunk = fdp.ConsumeBytes(fdp.ConsumeIntInRange(1, 16))
            buf[pos : pos + len(chunk)] = chunk
        elif op == 1:  # insert
            buf[pos:pos] = fdp.ConsumeBytes(fdp.ConsumeIntInRange(1, 16))
        elif op == 2:  # delete
            del buf[pos : pos + fdp.ConsumeIntInRange(1, 64)]
        else:  # truncate
            del buf[pos:]
    return bytes(buf)


def call_reader(reader: str, folder: Path):
    if reader == "mrclam":
        return lsoslam.datasets.load_mrclam(folder, 1)
    if reader == "freiburg":
        return lsoslam.datasets.load_freiburg(folder)
    return lsoslam.datasets.load_victoria_park(folder)


def decode(data: bytes) -> tuple[str, str, bytes]:
    """(reader, replaced file name, replaced file content) for one fuzz input."""
    if len(data) < 2:
        data = data + b"\x00" * (2 - len(data))
    reader = READERS[data[0] % 3]
    names = FILES[reader]
    name = names[(data[1] & 0x7F) % len(names)]
    payload = data[2:]
    content = _edit(BASE[reader][name], payload) if data[1] & 0x80 else payload
    return reader, name, content


# With LSOSLAM_FUZZ_CONTINUE=1 a finding does not stop the run: the first input of each
# distinct finding (exception type + innermost lsoslam frame) is saved under fuzz/findings/
# with its traceback, and fuzzing goes on. Without it (replay), the finding is raised.
CONTINUE = os.environ.get("LSOSLAM_FUZZ_CONTINUE") == "1"
FINDINGS = HERE / "findings"
SEEN: set[str] = set()


def _signature(exc: BaseException) -> str:
    if isinstance(exc, AssertionError) and exc.__cause__ is not None:
        return "Unnamed" + _signature(exc.__cause__)
    frames = traceback.extract_tb(exc.__traceback__)
    inner = [f for f in frames if "lsoslam" in f.filename] or frames
    f = inner[-1]
    return f"{type(exc).__name__}@{Path(f.filename).name}:{f.lineno}"


def _record(data: bytes, exc: BaseException, sig: str | None = None) -> None:
    sig = sig or _signature(exc)
    if sig in SEEN:
        return
    SEEN.add(sig)
    FINDINGS.mkdir(exist_ok=True)
    with open(FINDINGS / "signatures.txt", "a") as fh:
        fh.write(sig + "\n")
    stem = f"{len(SEEN):02d}_{sig.replace('@', '_at_').replace(':', '_')}_{hashlib.sha1(data).hexdigest()[:10]}"
    (FINDINGS / f"{stem}.bin").write_bytes(data)
    (FINDINGS / f"{stem}.txt").write_text("".join(traceback.format_exception(exc)))
    print(f"\n#### FINDING {sig} -> fuzz/findings/{stem}.bin", flush=True)


def check(reader: str, name: str, folder: Path) -> None:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numpy overflow warnings etc. are not findings
            call_reader(reader, folder)
    except ValueError as exc:
        msg = str(exc)
        if name not in msg:
            raise AssertionError(
                f"{reader}: ValueError for a malformed {name} does not name the file: {msg!r}"
            ) from exc


def TestOneInput(data: bytes) -> None:
    reader, name, content = decode(data)
    folder = FOLDERS[reader]
    target = folder / name
    target.write_bytes(content)
    try:
        check(reader, name, folder)
    except Exception as exc:  # noqa: BLE001 - every other exception is a finding
        if not CONTINUE:
            raise
        _record(data, exc)
    finally:
        target.write_bytes(BASE[reader][name])


def make_corpus() -> None:
    """Seed corpus: the small valid base files plus a few hand-made invalid ones."""
    base = base_files()
    root = HERE / "corpus"
    for reader in READERS:
        shutil.rmtree(root / reader, ignore_errors=True)
        (root / reader).mkdir(parents=True)
    samples: dict[str, list[tuple[int, bytes]]] = {r: [] for r in READERS}
    for r, files in base.items():
        for i, name in enumerate(FILES[r]):
            samples[r].append((i, files[name]))  # valid, whole file
    mr, fr = base["mrclam"], base["freiburg"]
    samples["mrclam"] += [
        (0, mr["Barcodes.dat"] + b"  6 \t 5\n"),  # duplicate barcode
        (1, b""),  # no landmarks at all
        (2, b"# comment only\n"),  # no odometry rows
        (2, mr["Robot1_Odometry.dat"].replace(b"0.086", b"nan", 1)),
        (3, mr["Robot1_Measurement.dat"].replace(b"61", b"6.5", 1)),  # fractional barcode
        (4, b"1 2 3 4\n"),  # a single ground-truth row
        (2, b"1 0 0\n0 0 0\n"),  # time decreasing
    ]
    samples["freiburg"] += [
        (0, b"SENSOR 1 1.0 0.0\n"),  # SENSOR before ODOMETRY
        (0, b"ODOMETRY 0 1 0\nSENSOR 99 1.0 0.0\n"),  # unknown id
        (0, b"ODOMETRY 0 1\n"),  # 3 fields
        (0, b"ODOMETRY 0 inf 0\n"),
        (1, b"1 2 1\n1 3 3\n"),  # duplicate id
        (1, b"-1 2 1\n"),
        (1, b""),
    ]
    vp = base["victoria"]
    samples["victoria"] += [
        (0, vp["VictoriaParkSinSincronizar.mat"][: len(vp["VictoriaParkSinSincronizar.mat"]) // 2]),
        (1, b"not a mat file"),
        (0, _mat_bytes({"time": np.array([[1.0, 0.5]]), "u": np.zeros((2, 2)), "TLsr": np.zeros((1, 0)),
                        "zt": np.empty((1, 0), dtype=object)})),
        (1, _mat_bytes({"timeGps": np.zeros((0, 1)), "La_m": np.zeros((0, 1)), "Lo_m": np.zeros((0, 1))})),
    ]
    total = 0
    for r, items in samples.items():
        for j, (i, content) in enumerate(items):
            blob = bytes([READERS.index(r), i]) + content
            (root / r / f"{j:02d}_{FILES[r][i]}").write_bytes(blob)
            total += len(blob)
    print(f"wrote {sum(map(len, samples.values()))} seeds, {total} bytes, under {root}")


def main() -> None:
    if "--make-corpus" in sys.argv:
        make_corpus()
        return
    setup()
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
