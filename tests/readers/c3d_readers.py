"""The field's C3D readers open facedyn's exports: ezc3d and the `c3d` package read each C3D written by
`facedyn invert --export-c3d` with the point count, labels (LABELS and LABELS2…), rate and frame count it
was written with, and the same points as the TRC written beside it (to 0.001 mm).

Usage: c3d_readers.py FILE.c3d FILE.trc [FILE.c3d FILE.trc …]. Prints one line per check and
"c3d-readers: N passed, M failed"; exits 1 when a check fails."""
import sys
import warnings

import c3d
import ezc3d
import numpy as np

warnings.filterwarnings("ignore", "No analog data")
results = []


def check(name, fn):
    try:
        fn()
        results.append(True)
        print(f"  ✓ {name}")
    except Exception as e:  # a failed check is reported and the others still run
        results.append(False)
        print(f"  ✗ {name}: {e!r}")


def read_trc(path):
    """Names, rate and frames × points × 3 of a TRC as facedyn writes it."""
    lines = open(path).read().split("\n")
    rate = float(lines[2].split("\t")[0])
    names = [n for n in lines[3].split("\t")[2:] if n]
    rows = [l.split("\t") for l in lines[6:] if l.strip()]
    xyz = np.array([[float(v) for v in r[2 : 2 + 3 * len(names)]] for r in rows])
    return names, rate, xyz.reshape(len(rows), len(names), 3)


def labels(params, key):
    out, k = [], 1
    while (name := key if k == 1 else f"{key}{k}") in params:
        out += [s.strip() for s in params[name]["value"]]
        k += 1
    return out


def with_ezc3d(c3d_path, names, rate, xyz):
    e = ezc3d.c3d(c3d_path)
    pts = e["data"]["points"]  # 4 × points × frames
    p = e["parameters"]["POINT"]
    assert pts.shape[1:] == (len(names), xyz.shape[0]), f"shape {pts.shape}"
    assert labels(p, "LABELS") == names, "labels differ"
    assert abs(p["RATE"]["value"][0] - rate) < 1e-6, f"rate {p['RATE']['value']}"
    assert p["UNITS"]["value"][0].strip() == "mm", f"units {p['UNITS']['value']}"
    worst = np.abs(pts[:3].transpose(2, 1, 0) - xyz).max()
    assert worst <= 1e-3, f"points differ by {worst} mm"


def with_c3d_package(c3d_path, names, rate, xyz):
    with open(c3d_path, "rb") as f:
        r = c3d.Reader(f)
        frames = [p[:, :3] for _, p, _ in r.read_frames()]
        assert (r.first_frame, r.last_frame) == (1, xyz.shape[0]), f"frames {r.first_frame} … {r.last_frame}"
        assert r.point_used == len(names) and abs(r.point_rate - rate) < 1e-6
        assert [s.strip() for s in r.point_labels] == names[: len(r.point_labels)], "labels differ"
    worst = np.abs(np.array(frames) - xyz).max()
    assert worst <= 1e-3, f"points differ by {worst} mm"


args = sys.argv[1:]
for c3d_path, trc_path in zip(args[::2], args[1::2]):
    names, rate, xyz = read_trc(trc_path)
    what = f"{c3d_path.split('/')[-1]} ({len(names)} points, {xyz.shape[0]} frames at {rate:g} Hz)"
    check(f"ezc3d {ezc3d.__version__ if hasattr(ezc3d, '__version__') else ''} reads {what}", lambda: with_ezc3d(c3d_path, names, rate, xyz))
    check(f"c3d {c3d.__version__} reads {what}", lambda: with_c3d_package(c3d_path, names, rate, xyz))
passed = sum(results)
print(f"c3d-readers: {passed} passed, {len(results) - passed} failed")
sys.exit(0 if results and passed == len(results) else 1)
