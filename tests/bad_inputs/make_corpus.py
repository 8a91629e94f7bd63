"""Regenerate the binary and derived files of the bad-input corpus (deterministic).

Run from anywhere: ``python tests/bad_inputs/make_corpus.py``. The YAML designs, CSVs and
fake engines are plain text files kept as they are; this script writes the files that
are binary or cut from real output: garbage files, photos, and the broken dumps (cut
from ``tests/data/small_pile_hwr_seed1.dump``, a real LIGGGHTS pile of the small rig).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DUMP = HERE.parent / "data" / "small_pile_hwr_seed1.dump"


def garbage(n: int, seed: int) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


def main() -> None:
    (HERE / "binary_garbage.yaml").write_bytes(b"\x89PNG\r\n\x1a\n" + garbage(400, 1))
    (HERE / "csv" / "binary.csv").write_bytes(b"\xff\xfe" + garbage(400, 2))

    # dumps: read by the post-processor after a (fake) LIGGGHTS run
    d = HERE / "dumps"
    d.mkdir(exist_ok=True)
    lines = DUMP.read_bytes().split(b"\n")
    head, atoms = lines[:9], [ln for ln in lines[9:] if ln.strip()]
    (d / "empty.dump").write_bytes(b"")
    (d / "header_only.dump").write_bytes(b"\n".join(head) + b"\n")
    (d / "truncated_atoms.dump").write_bytes(b"\n".join(head + atoms[:40]) + b"\n" + atoms[40][:25])
    (d / "garbage.dump").write_bytes(garbage(3000, 3))
    no_radius = [b"ITEM: ATOMS id type mol x y z vx vy vz"] + [
        b" ".join(a.split()[:6] + a.split()[7:]) for a in atoms[:60]]
    (d / "no_radius_column.dump").write_bytes(
        b"\n".join(head[:3] + [b"60"] + head[4:8] + no_radius) + b"\n")
    bad = list(atoms[:60])
    bad[17] = bad[17].replace(bad[17].split()[3], b"-nan(ind)x")
    (d / "non_numeric_value.dump").write_bytes(b"\n".join(head[:3] + [b"60"] + head[4:9] + bad) + b"\n")
    top = sorted(atoms, key=lambda a: float(a.split()[5]))[:3]  # three spheres on the plate: no pile
    (d / "no_pile.dump").write_bytes(b"\n".join(head[:3] + [b"3"] + head[4:9] + top) + b"\n")
    (d / "status_truncated.json").write_text('{"jammed": 0, "settled": 1, "taps": 0, "sim_time_s": 0.5, "n_sp')

    # photos: read by `ricecal measure`
    import cv2

    p = HERE / "photos"
    p.mkdir(exist_ok=True)
    cv2.imwrite(str(p / "uniform_grey.png"), np.full((240, 320, 3), 200, np.uint8))
    plate = np.full((240, 320, 3), 220, np.uint8)
    plate[180:, :] = 40  # a dark plate under a bright backdrop, and nothing on it
    cv2.imwrite(str(p / "plate_no_pile.png"), plate)
    cv2.imwrite(str(p / "noise.png"), np.random.default_rng(4).integers(0, 256, (72, 96, 3), dtype=np.uint8))
    ok, buf = cv2.imencode(".png", plate)
    (p / "truncated.png").write_bytes(buf.tobytes()[: len(buf) // 3])
    (p / "empty.png").write_bytes(b"")
    (p / "text_named.jpg").write_text("this is not a JPEG\n")


if __name__ == "__main__":
    main()
