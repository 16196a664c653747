"""Certified ellipses: the time of one ellipse certificate, the boxes it uses, and the time to re-check it.

Cases: the circle law (k = 1, omega = 1, R = 2: the paper's Fig 7 system) and the spiral leader
(k = 1, omega = 2, R = 2, k1 = 1, kappa = 1: the paper's worked example). For each, the steps of
``herdkit certify --method ellipse`` are timed apart, in one process, ``--repeat`` times (the
fastest and the median are printed; other jobs may share the cores):

* ``ellipse``: herdkit.roa.leader_ellipse with certify's sampling options (the shape to prove);
* ``prove``: largest_certified_ellipse on that ellipse (the Krawczyk test, the best-first level
  search and the certificate's subdivision);
* ``total``: the whole certificate from the model (both of the above, as the command runs it);
* ``check``: check_certificate on the written file's content.

Target: a certificate in at most 10 s on 2 cores (the total).

A third case, ``polygon``: certify_polygon for the circle law (the polygon along the stable
manifold, proved by Poincare-Bendixson) and check_certificate on its file; target: at most
2 min on 2 cores, area >= 95 % of the exact basin's 7.9572 and PI-ROA radius >= 1.30.

Two more polygon cases (Poincare-Bendixson with a fitted Dulac function B = exp(phi) for the
spiral leader):

* ``polygon, spiral leader``: certify_polygon(params, kappa=1) for the spiral leader (a trapping
  polygon around the circle r = kappa, every start on that circle proved to converge), timed
  side by side with a baseline run in which the cover's boxes use the natural first-order
  enclosure of div(B f) / B only (no mean-value form from second derivatives): the ratio of
  the times and of the boxes is printed; target: contains_kappa_circle true in at most 60 s;
* ``polygon, follower``: the follower once the leader has settled (the circle law at R*);
  target: area >= 95 % of the settled follower's exact basin (0.7476).

Usage::

    python benchmarks/bench_certify.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import herdkit as hk
from herdkit.certify import check_certificate, largest_certified_ellipse, read_certificate
from herdkit.certify.ellipse import SAMPLING
from herdkit.certify.polygon import certify_polygon
from herdkit.roa import leader_ellipse

CASES = {
    "circle law (k=1, omega=1, R=2)": (hk.HerdingParams(k=1.0, omega=1.0, R=2.0, k1=0.0), None),
    "spiral leader (k=1, omega=2, R=2, k1=1, kappa=1)": (hk.HerdingParams(k=1.0, omega=2.0, R=2.0, k1=1.0), 1.0),
}


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    report = {}
    for name, (params, kappa) in CASES.items():
        times: dict[str, list[float]] = {"ellipse": [], "prove": [], "total": [], "check": []}
        for _ in range(args.repeat):
            ell, t = timed(lambda: leader_ellipse(params, kappa, **SAMPLING))
            times["ellipse"].append(t)
            cert, t = timed(lambda: largest_certified_ellipse(params, kappa, ellipse=ell))
            times["prove"].append(t)
            whole, t = timed(lambda: largest_certified_ellipse(params, kappa))
            times["total"].append(t)
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "cert.json"
                whole.write(path)
                size = path.stat().st_size
                data = read_certificate(path)
                result, t = timed(lambda: check_certificate(data))
                times["check"].append(t)
            assert cert.certified and whole.certified and result.valid, (cert.message, result.reason)
        verdicts = {v: sum(1 for b in whole.boxes if b[2] == v) for v in ("outside", "core", "decrease")}
        row = {"certified": whole.certified, "area": whole.area, "shape_area": whole.shape_area,
               "boxes": len(whole.boxes), "verdicts": verdicts, "file_bytes": size,
               **{f"{k}_s_min": min(v) for k, v in times.items()},
               **{f"{k}_s_median": statistics.median(v) for k, v in times.items()}}
        report[name] = row
        print(f"{name}: certified {whole.certified}, area {whole.area:.6g} (sampled shape {whole.shape_area:.6g}), "
              f"{len(whole.boxes)} boxes ({verdicts['outside']} outside, {verdicts['core']} core, "
              f"{verdicts['decrease']} decreasing), file {size / 1e3:.0f} kB")
        for k, v in times.items():
            print(f"  {k:8s} min {min(v):6.2f} s   median {statistics.median(v):6.2f} s")
        print(f"  target: total <= 10 s: {'met' if min(times['total']) <= 10.0 else 'MISSED'}")
    report["polygon, circle law (k=1, omega=1, R=2)"] = polygon_case(args.repeat)
    report["polygon, spiral leader (kappa=1)"] = spiral_case(args.repeat)
    report["polygon, follower (kappa=1)"] = follower_case(args.repeat)
    print(json.dumps(report, indent=1))


def spiral_case(repeat: int) -> dict:
    from herdkit.certify.polygon import Checker

    params = CASES["spiral leader (k=1, omega=2, R=2, k1=1, kappa=1)"][0]
    times: dict[str, list[float]] = {"prove": [], "check": [], "baseline": []}
    centred = Checker._centred
    for _ in range(repeat):
        cert, t = timed(lambda: certify_polygon(params, kappa=1.0))
        times["prove"].append(t)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "spiral.json"
            cert.write(path)
            size = path.stat().st_size
            result, t = timed(lambda: check_certificate(read_certificate(path)))
            times["check"].append(t)
        assert cert.certified and cert.contains_kappa_circle and result.valid, (cert.message, result.reason)
        Checker._centred = lambda self, box, natural: natural  # the baseline: natural enclosures only
        try:
            base, t = timed(lambda: certify_polygon(params, kappa=1.0))
        finally:
            Checker._centred = centred
        times["baseline"].append(t)
        assert base.certified
    s = cert.summary()
    ratio = min(times["baseline"]) / min(times["prove"])
    print(f"polygon, spiral leader kappa = 1: certified {cert.certified}, contains_kappa_circle "
          f"{cert.contains_kappa_circle}, area {cert.area:.6g}, PI-ROA radius {cert.pi_roa_radius:.6g}, "
          f"{s['vertices']} vertices, {s['boxes']} boxes (baseline {len(base.cover)}: "
          f"{len(base.cover) / len(cert.cover):.1f}x as many), file {size / 1e3:.0f} kB")
    for k, v in times.items():
        print(f"  {k:8s} min {min(v):6.2f} s   median {statistics.median(v):6.2f} s")
    print(f"  mean-value form vs natural enclosures: {ratio:.2f}x faster")
    ok = min(times["prove"]) <= 60.0 and cert.contains_kappa_circle
    print(f"  target: contains_kappa_circle in <= 60 s: {'met' if ok else 'MISSED'}")
    return {"certified": cert.certified, "contains_kappa_circle": cert.contains_kappa_circle, "area": cert.area,
            "pi_roa_radius": cert.pi_roa_radius, "vertices": s["vertices"], "boxes": s["boxes"],
            "baseline_boxes": len(base.cover), "speedup": ratio, "file_bytes": size,
            **{f"{k}_s_min": min(v) for k, v in times.items()},
            **{f"{k}_s_median": statistics.median(v) for k, v in times.items()}}


def follower_case(repeat: int) -> dict:
    from herdkit.certify import follower_model

    model, _ = follower_model(CASES["spiral leader (k=1, omega=2, R=2, k1=1, kappa=1)"][0], 1.0)
    times: dict[str, list[float]] = {"prove": []}
    for _ in range(repeat):
        cert, t = timed(lambda: certify_polygon(model))
        times["prove"].append(t)
        assert cert.certified
    print(f"polygon, follower (R* = {model.R:.9g}): certified {cert.certified}, area {cert.area:.6g} "
          f"({cert.area / 0.7476:.1%} of 0.7476), PI-ROA radius {cert.pi_roa_radius:.6g}")
    for k, v in times.items():
        print(f"  {k:8s} min {min(v):6.2f} s   median {statistics.median(v):6.2f} s")
    print(f"  target: area >= 95 %: {'met' if cert.area >= 0.95 * 0.7476 else 'MISSED'}")
    return {"certified": cert.certified, "area": cert.area, "pi_roa_radius": cert.pi_roa_radius,
            "R_star": model.R, **{f"{k}_s_min": min(v) for k, v in times.items()}}


def polygon_case(repeat: int) -> dict:
    params = CASES["circle law (k=1, omega=1, R=2)"][0]
    times: dict[str, list[float]] = {"prove": [], "check": []}
    for _ in range(repeat):
        cert, t = timed(lambda: certify_polygon(params))
        times["prove"].append(t)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "polygon.json"
            cert.write(path)
            size = path.stat().st_size
            data = read_certificate(path)
            result, t = timed(lambda: check_certificate(data))
            times["check"].append(t)
        assert cert.certified and result.valid, (cert.message, result.reason)
    s = cert.summary()
    print(f"polygon, circle law: certified {cert.certified}, area {cert.area:.6g} ({cert.area / 7.9572:.1%} of 7.9572), "
          f"PI-ROA radius {cert.pi_roa_radius:.6g}, {s['vertices']} vertices, {s['edge_pieces']} edge pieces, "
          f"{s['boxes']} boxes, file {size / 1e3:.0f} kB")
    for k, v in times.items():
        print(f"  {k:8s} min {min(v):6.2f} s   median {statistics.median(v):6.2f} s")
    ok = min(times["prove"]) <= 120.0 and cert.area >= 0.95 * 7.9572 and cert.pi_roa_radius >= 1.30
    print(f"  target: <= 2 min, area >= 95 %, PI-ROA radius >= 1.30: {'met' if ok else 'MISSED'}")
    return {"certified": cert.certified, "area": cert.area, "pi_roa_radius": cert.pi_roa_radius,
            "vertices": s["vertices"], "edge_pieces": s["edge_pieces"], "boxes": s["boxes"], "file_bytes": size,
            **{f"{k}_s_min": min(v) for k, v in times.items()},
            **{f"{k}_s_median": statistics.median(v) for k, v in times.items()}}


if __name__ == "__main__":
    main()
