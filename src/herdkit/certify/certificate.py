"""Certificate files: an ellipse or polygon proof written out, and re-verified from the file alone.

A certificate is one JSON object in which every number is a ``float.hex`` string
(exactly the double that was used, with no decimal rounding):

* ``format`` ("herdkit-certificate"), ``version`` (1), ``method`` ("ellipse"),
  ``precision`` (bits of the ball arithmetic);
* ``model`` (:meth:`herdkit.model.Model.to_dict`, its numbers as hex strings) and ``kappa``
  (null for the circle law);
* ``equilibrium``: the Krawczyk ``box`` X, the ``preconditioner`` Y and the ``enclosure``
  Z ⊇ K(X) (boxes are [u_lo, u_hi, v_lo, v_hi]);
* ``set``: ``{"type": "ellipse", "center": c, "matrix": A}``, the set (x − c)ᵀ A (x − c) ≤ 1;
* ``core``: the core ``box`` K and the ``bound`` (< 0) of the largest eigenvalue of A J + Jᵀ A over it;
* ``root``: the square that the subdivision starts from, and ``boxes``: one row
  [path, verdict, u_lo, u_hi, v_lo, v_hi, bound] per box (``box_columns`` names them);
* ``summary``: decimal numbers for a reader (area, PI-ROA radius, versions); the check
  does not use them.

A polygon certificate (``method`` "polygon", see :mod:`.polygon`) has instead ``set``
``{"type": "polygon", "vertices": [...]}``, ``dulac`` (``{"function": "1"}``, or
``{"function": "exp(phi)", "monomials": [[i, j], ...], "coefficients": [...]}`` for
B = exp(Σ c u^i v^j)), ``edges`` as rows [edge, path, bound] and boxes whose verdicts are
regular, equilibrium or outside; ``kappa`` is the spiral leader's κ (null for the circle law).

:func:`check_certificate` trusts nothing but the model's formulas and Arb: it re-runs
the Krawczyk test, recomputes the cover level, checks that the root contains the
ellipse, that the boxes tile the root (each split has both halves, each box is the one
its path names), the core's eigenvalue bound, and every box's bound, which must be
exactly what the same ball arithmetic gives (and < 0 for a decreasing box, above the
cover level for an outside one). The first failure is the reason of the rejection.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flint import arb, ctx

from ..model import Model
from . import _arb
from ._arb import float_lower, float_upper
from .ellipse import Problem, box_of_path, missing_piece
from .equilibrium import classify_jacobian, box_arbs, inside_interior, krawczyk, hull_box

__all__ = ["FORMAT", "CheckResult", "certificate_dict", "write_certificate", "read_certificate", "check_certificate"]

FORMAT = "herdkit-certificate"
VERSION = 1
BOX_COLUMNS = ["path", "verdict", "u_lo", "u_hi", "v_lo", "v_hi", "bound"]
EDGE_COLUMNS = ["edge", "path", "bound"]


class Rejected(Exception):
    """A certificate that does not prove its claim; the message is the reason."""


# --------------------------------------------------------------------------- exact numbers


def hexf(x: float) -> str:
    return float(x).hex()


def unhex(s: Any, what: str) -> float:
    """A finite float from a float.hex string; Rejected otherwise."""
    if not isinstance(s, str):
        raise Rejected(f"{what} is not a float.hex string")
    try:
        x = float.fromhex(s)
    except (ValueError, OverflowError):
        raise Rejected(f"{what} ({s[:40]!r}) is not a float.hex string") from None
    if not math.isfinite(x):
        raise Rejected(f"{what} is not finite")
    return x


def _hexify(obj: Any) -> Any:
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (int, float)):
        return hexf(float(obj))
    if isinstance(obj, dict):
        return {k: _hexify(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_hexify(v) for v in obj]
    raise TypeError(f"cannot write {type(obj).__name__} in a certificate")


def _unhexify(obj: Any, what: str) -> Any:
    """The inverse of :func:`_hexify` for a model table: strings that read as float.hex become floats."""
    if isinstance(obj, dict):
        return {k: _unhexify(v, f"{what}.{k}") for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unhexify(v, what) for v in obj]
    if isinstance(obj, str) and (obj.startswith("0x") or obj.startswith("-0x")):
        return unhex(obj, what)
    return obj


def _box(row: Any, what: str) -> tuple[float, float, float, float]:
    if not isinstance(row, list) or len(row) != 4:
        raise Rejected(f"{what} is not a box [u_lo, u_hi, v_lo, v_hi]")
    b = tuple(unhex(x, what) for x in row)
    if not (b[0] <= b[1] and b[2] <= b[3]):
        raise Rejected(f"{what} has a lower end above its upper end")
    return b  # type: ignore[return-value]


# --------------------------------------------------------------------------- writing


def certificate_dict(cert: Any) -> dict[str, Any]:
    """The JSON object of a certified ellipse or polygon (ValueError when ``cert`` is not certified)."""
    from .polygon import PolygonCertificate

    if isinstance(cert, PolygonCertificate):
        return _polygon_dict(cert)
    if not cert.certified:
        raise ValueError("only a certified ellipse can be written as a certificate; this proof left boxes undecided.")
    import flint

    from .._version import __version__

    eq = cert.equilibrium
    c, A = cert.center, cert.A
    return {
        "format": FORMAT,
        "version": VERSION,
        "method": "ellipse",
        "claim": ("the ellipse (x - c)^T A (x - c) <= 1 of `set` lies in the basin of attraction of the one "
                  "equilibrium in `equilibrium.box` (enclosed in `equilibrium.enclosure`) of a lone evader's field "
                  "in the frame turning with the pursuer, for `model` and `kappa`"),
        "precision": cert.precision,
        "model": _hexify(cert.model.to_dict()),
        "kappa": None if cert.kappa is None else hexf(cert.kappa),
        "equilibrium": _equilibrium_dict(eq),
        "set": {"type": "ellipse", "center": [hexf(c[0]), hexf(c[1])],
                "matrix": [[hexf(A[0, 0]), hexf(A[0, 1])], [hexf(A[1, 0]), hexf(A[1, 1])]]},
        "core": None if cert.core is None else {"box": [hexf(x) for x in cert.core], "bound": hexf(cert.core_bound)},
        "root": [hexf(x) for x in cert.root],
        "box_columns": BOX_COLUMNS,
        "boxes": [[path, verdict, *(hexf(x) for x in box), None if bound is None else hexf(bound)]
                  for path, box, verdict, bound in cert.boxes],
        "summary": {"area": cert.area, "pi_roa_radius": cert.pi_roa_radius, "equilibrium": eq.to_dict(),
                    "boxes": len(cert.boxes), "seconds": cert.seconds, "herdkit": __version__,
                    "python-flint": flint.__version__},
    }


def _equilibrium_dict(eq: Any) -> dict[str, Any]:
    """A certificate's equilibrium entry (what :func:`_equilibrium_entry` reads back): the Krawczyk box, its
    preconditioner, the enclosure and the kind, every number as a hex float."""
    return {"box": [hexf(x) for x in eq.box], "preconditioner": [[hexf(x) for x in row] for row in eq.preconditioner],
            "enclosure": [hexf(x) for x in eq.enclosure], "kind": eq.kind}


def _polygon_dict(cert: Any) -> dict[str, Any]:
    if not cert.certified:
        raise ValueError("only a certified polygon can be written as a certificate; this proof left pieces undecided.")
    import flint

    from .._version import __version__

    eq = cert.equilibrium
    return {
        "format": FORMAT,
        "version": VERSION,
        "method": "polygon",
        "claim": ("the polygon `set.vertices` (counter-clockwise) lies in the basin of attraction of the one "
                  "equilibrium in `equilibrium.box` of a lone evader's field in the frame turning with the pursuer, "
                  "for `model` and `kappa`: the field points strictly inwards on every edge, the only zero of "
                  "the field in the polygon is that equilibrium, and div(B f) < 0 on it for the Dulac function B of "
                  "`dulac` (Bendixson-Dulac), so by Poincare-Bendixson every solution starting in it converges to "
                  "the equilibrium"),
        "precision": cert.precision,
        "model": _hexify(cert.model.to_dict()),
        "kappa": None if cert.kappa is None else hexf(cert.kappa),
        "equilibrium": _equilibrium_dict(eq),
        "set": {"type": "polygon", "vertices": [[hexf(u), hexf(v)] for u, v in cert.vertices]},
        "dulac": _dulac_dict(cert.dulac),
        "edge_columns": EDGE_COLUMNS,
        "edges": [[i, path, hexf(bound)] for i, path, bound in cert.edges],
        "root": [hexf(x) for x in cert.root],
        "box_columns": BOX_COLUMNS,
        "boxes": [[path, verdict, *(hexf(x) for x in box), None if bound is None else hexf(bound)]
                  for path, box, verdict, bound in cert.cover],
        "summary": {"area": cert.area, "pi_roa_radius": cert.pi_roa_radius, "equilibrium": eq.to_dict(),
                    "vertices": len(cert.vertices), "edge_pieces": len(cert.edges), "boxes": len(cert.cover),
                    "contains_kappa_circle": cert.contains_kappa_circle,
                    "seconds": cert.seconds, "herdkit": __version__, "python-flint": flint.__version__},
    }


def _dulac_dict(dulac: Any) -> dict[str, Any]:
    if dulac.is_one:
        return {"function": "1", "checked": "div f < 0 on every box of the cover that is not outside"}
    return {"function": "exp(phi)", "monomials": [list(m) for m in dulac.monomials],
            "coefficients": [hexf(c) for c in dulac.coefficients],
            "checked": ("div f + grad(phi) . f < 0, phi = sum of coefficients[n] u^i v^j with (i, j) = monomials[n], "
                        "on every box of the cover that is not outside")}


def write_certificate(cert: Any, path: str | Path) -> None:
    from .._io import atomic_write

    text = json.dumps(certificate_dict(cert), allow_nan=False, separators=(",", ":")) + "\n"
    atomic_write(Path(path), lambda fh: fh.write(text.encode("utf-8")))


def read_certificate(path: str | Path, *, argument: str = "path") -> dict[str, Any]:
    """The JSON object of a certificate file; ValueError (naming ``argument``) when it is not one."""
    from .._io import read_text_file

    p = Path(path)
    if p.is_dir():
        raise ValueError(f"`{argument}` {str(p)!r} is a folder, not a certificate file.")
    text = read_text_file(p, argument=argument, kind="certificate (JSON)")
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise ValueError(f"`{argument}` {str(p)!r} is not JSON, so not a herdkit certificate.") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"`{argument}` {str(p)!r} is not a herdkit certificate (no \"format\": \"{FORMAT}\").")
    return data


# --------------------------------------------------------------------------- checking


@dataclass(frozen=True)
class CheckResult:
    """The verdict of :func:`check_certificate`: ``valid``, else the ``reason``; ``summary`` of what was proved."""

    valid: bool
    reason: str
    summary: dict

    def to_dict(self) -> dict[str, Any]:
        return {"valid": self.valid, "reason": self.reason, **self.summary}


def check_certificate(data: dict[str, Any]) -> CheckResult:
    """Re-verify a certificate (the JSON object) from its content alone; see the module docstring."""
    try:
        summary = _check(data)
    except Rejected as exc:
        return CheckResult(False, str(exc), {})
    return CheckResult(True, "", summary)


def _get(data: dict, key: str) -> Any:
    if key not in data:
        raise Rejected(f"the certificate has no {key!r}")
    return data[key]


def _check(data: dict[str, Any]) -> dict[str, Any]:
    if _get(data, "version") != VERSION:
        raise Rejected(f"the certificate's version is {data.get('version')!r}; this herdkit reads version {VERSION}")
    method = _get(data, "method")
    if method not in ("ellipse", "polygon"):
        raise Rejected(f"the certificate's method {data.get('method')!r} is not 'ellipse' or 'polygon'")
    prec = _get(data, "precision")
    if isinstance(prec, bool) or not isinstance(prec, int) or not 53 <= prec <= 4096:
        raise Rejected("the certificate's precision is not a number of bits in [53, 4096]")
    model_data = _unhexify(_get(data, "model"), "model")
    try:
        model = Model.from_dict(model_data)
        _arb.check_model(model)
    except (ValueError, TypeError) as exc:
        raise Rejected(f"the model is not one a certificate covers ({exc})") from None
    kappa_raw = _get(data, "kappa")
    if model.is_circle_law:
        kappa = 0.0
    else:
        kappa = unhex(kappa_raw, "kappa")
        if not kappa > 0:
            raise Rejected("kappa is not positive")
    with ctx.workprec(prec):
        if method == "polygon":
            return _check_polygon(data, model, kappa)
        return _check_ellipse(data, model, kappa)


def _check_polygon(data: dict[str, Any], model: Model, kappa: float) -> dict[str, Any]:
    from .polygon import COVER_VERDICTS, check_polygon

    from .polygon import Dulac

    if model.is_circle_law and _get(data, "kappa") is not None:
        raise Rejected("a polygon certificate of the circle law has no kappa")
    X, Y, Z = _equilibrium_entry(data)
    s = _get(data, "set")
    if not isinstance(s, dict) or s.get("type") != "polygon":
        raise Rejected("the set is not a polygon")
    raw = _get(s, "vertices")
    if not (isinstance(raw, list) and len(raw) >= 3 and all(isinstance(r, list) and len(r) == 2 for r in raw)):
        raise Rejected("the polygon's vertices are not a list of at least 3 points (u, v)")
    vertices = [(unhex(r[0], "a vertex"), unhex(r[1], "a vertex")) for r in raw]
    dulac_raw = _get(data, "dulac")
    if not isinstance(dulac_raw, dict) or dulac_raw.get("function") not in ("1", "exp(phi)"):
        raise Rejected("the Dulac function is not B = 1 or B = exp(phi), the ones this herdkit checks")
    if dulac_raw["function"] == "1":
        dulac = Dulac()
    else:
        mons, coefs = _get(dulac_raw, "monomials"), _get(dulac_raw, "coefficients")
        if not (isinstance(mons, list) and isinstance(coefs, list) and len(mons) == len(coefs) and mons
                and all(isinstance(m, list) and len(m) == 2 and all(isinstance(e, int) and not isinstance(e, bool)
                                                                    and 0 <= e <= 20 for e in m) for m in mons)):
            raise Rejected("the Dulac polynomial's monomials are not pairs of exponents (i, j), one per coefficient")
        dulac = Dulac(mons, [unhex(c, "a Dulac coefficient") for c in coefs])
    if _get(data, "edge_columns") != EDGE_COLUMNS:
        raise Rejected(f"the edge columns are not {EDGE_COLUMNS}")
    edge_rows = []
    for k, row in enumerate(_get(data, "edges") if isinstance(data.get("edges"), list) else [None]):
        if not (isinstance(row, list) and len(row) == 3 and isinstance(row[0], int) and not isinstance(row[0], bool)
                and isinstance(row[1], str) and set(row[1]) <= {"0", "1"}):
            raise Rejected(f"edge piece {k} is not a row [edge, path, bound]")
        edge_rows.append((row[0], row[1], unhex(row[2], f"edge piece {k}'s bound")))
    root = _box(_get(data, "root"), "the root box")
    if _get(data, "box_columns") != BOX_COLUMNS:
        raise Rejected(f"the box columns are not {BOX_COLUMNS}")
    rows = _get(data, "boxes")
    if not isinstance(rows, list):
        raise Rejected("the boxes are not a list")
    cover_rows = []
    for k, row in enumerate(rows):
        if not (isinstance(row, list) and len(row) == 7 and isinstance(row[0], str) and set(row[0]) <= {"0", "1"}
                and row[1] in COVER_VERDICTS):
            raise Rejected(f"box {k} is not a row [path, verdict, u_lo, u_hi, v_lo, v_hi, bound]")
        bound = None if row[1] == "outside" else unhex(row[6], f"box {k}'s bound")
        cover_rows.append((row[0], row[1], _box(row[2:6], f"box {k}"), bound))
    return check_polygon(Rejected, vertices, X, Y, Z, model, root, edge_rows, cover_rows, kappa, dulac)


def _equilibrium_entry(data: dict[str, Any]) -> tuple:
    """(box X, preconditioner Y, enclosure Z) of the certificate's equilibrium, each checked for its form."""
    eq = _get(data, "equilibrium")
    if not isinstance(eq, dict):
        raise Rejected("the equilibrium is not a table")
    X = _box(_get(eq, "box"), "the equilibrium's box")
    Y_raw = _get(eq, "preconditioner")
    if not (isinstance(Y_raw, list) and len(Y_raw) == 2 and all(isinstance(r, list) and len(r) == 2 for r in Y_raw)):
        raise Rejected("the equilibrium's preconditioner is not a 2 x 2 matrix")
    Y = [[unhex(x, "the preconditioner") for x in row] for row in Y_raw]
    Z = _box(_get(eq, "enclosure"), "the equilibrium's enclosure")
    return X, Y, Z


def _check_ellipse(data: dict[str, Any], model: Model, kappa: float) -> dict[str, Any]:
    X, Y, Z = _equilibrium_entry(data)
    ku, kv = krawczyk(model, kappa, X, Y)
    if not inside_interior(ku, kv, X):
        raise Rejected("the Krawczyk test fails on the equilibrium's box: K(X) is not inside X, so no unique "
                       "equilibrium is proved there")
    k_box = hull_box(ku, kv)
    if not (Z[0] <= k_box[0] and k_box[1] <= Z[1] and Z[2] <= k_box[2] and k_box[3] <= Z[3]):
        raise Rejected("the equilibrium's enclosure does not contain K(X), where the equilibrium is proved to lie")
    _, J = _arb.jacobian_enclosure(model, kappa, *box_arbs(Z))
    kind = classify_jacobian(J)[0]
    if kind != "stable":
        raise Rejected(f"the equilibrium is not proved stable on its enclosure (it is {kind})")

    s = _get(data, "set")
    if not isinstance(s, dict) or s.get("type") != "ellipse":
        raise Rejected("the set is not an ellipse")
    c_raw, A_raw = _get(s, "center"), _get(s, "matrix")
    if not (isinstance(c_raw, list) and len(c_raw) == 2):
        raise Rejected("the ellipse's centre is not a point (u, v)")
    if not (isinstance(A_raw, list) and len(A_raw) == 2 and all(isinstance(r, list) and len(r) == 2 for r in A_raw)):
        raise Rejected("the ellipse's matrix is not 2 x 2")
    c = (unhex(c_raw[0], "the centre"), unhex(c_raw[1], "the centre"))
    A = [[unhex(x, "the matrix") for x in row] for row in A_raw]
    if A[0][1] != A[1][0]:
        raise Rejected("the ellipse's matrix is not symmetric")
    problem = Problem(model, kappa, c, (A[0][0], A[0][1], A[1][1]), Z)
    if not problem.positive_definite:
        raise Rejected("the ellipse's matrix is not proved positive definite")
    if not problem.cover.is_finite():
        raise Rejected("the ellipse's cover level is not finite")

    root = _box(_get(data, "root"), "the root box")
    hu, hv = problem.bounding_half_widths()
    cu, cv = arb(c[0]), arb(c[1])
    if not (cu - hu >= root[0] and cu + hu <= root[1] and cv - hv >= root[2] and cv + hv <= root[3]):
        raise Rejected("the root box does not contain the ellipse, so the boxes do not cover it")

    core_raw = _get(data, "core")
    core = None
    if core_raw is not None:
        if not isinstance(core_raw, dict):
            raise Rejected("the core is not a table")
        core = _box(_get(core_raw, "box"), "the core box")
        stored = unhex(_get(core_raw, "bound"), "the core's bound")
        if not problem.contains_enclosure(core):
            raise Rejected("the core box does not contain the equilibrium's enclosure")
        bound = float_upper(problem.core_bound(core))
        if bound != stored:
            raise Rejected(f"the core's eigenvalue bound {stored!r} is not the recomputed {bound!r}")
        if not bound < 0:
            raise Rejected(f"the core's eigenvalue bound {bound!r} is not negative, so A J + J^T A is not proved "
                           "negative definite there")

    if _get(data, "box_columns") != BOX_COLUMNS:
        raise Rejected(f"the box columns are not {BOX_COLUMNS}")
    rows = _get(data, "boxes")
    if not isinstance(rows, list):
        raise Rejected("the boxes are not a list")
    paths = []
    for i, row in enumerate(rows):
        if not (isinstance(row, list) and len(row) == 7 and isinstance(row[0], str) and set(row[0]) <= {"0", "1"}
                and row[1] in ("outside", "core", "decrease")):
            raise Rejected(f"box {i} is not a row [path, verdict, u_lo, u_hi, v_lo, v_hi, bound]")
        paths.append(row[0])
    gap = missing_piece(paths)
    if gap is not None:
        raise Rejected(f"the boxes do not tile the root box ({gap}), so they do not cover the ellipse")
    counts = {"outside": 0, "core": 0, "decrease": 0}
    for i, row in enumerate(rows):
        path, verdict = row[0], row[1]
        box = _box(row[2:6], f"box {i}")
        if box != box_of_path(root, path):
            raise Rejected(f"box {i} is not the box its path {path!r} names in the subdivision of the root")
        counts[verdict] += 1
        if verdict == "core":
            if core is None or not (core[0] <= box[0] and box[1] <= core[1] and core[2] <= box[2] and box[3] <= core[3]):
                raise Rejected(f"box {i} is marked core but does not lie in the core box")
            continue
        stored = unhex(row[6], f"box {i}'s bound")
        if verdict == "outside":
            q = problem.q_lower(box)
            bound = float_lower(q)
            if bound != stored:
                raise Rejected(f"box {i}'s bound {stored!r} is not the recomputed {bound!r}")
            if not q > problem.cover_hi:
                raise Rejected(f"box {i} is marked outside but is not proved outside the ellipse")
        else:
            enc, _ = problem.vdot(box)
            bound = float_upper(enc)
            if bound != stored:
                raise Rejected(f"box {i}'s bound {stored!r} is not the recomputed {bound!r}")
            if not bound < 0:
                raise Rejected(f"box {i}'s bound {bound!r} on V-dot is not negative")
    import numpy as np

    from .ellipse import disc_radius

    M = np.array(A)
    return {"method": "ellipse", "model": model.to_dict(), "kappa": None if model.is_circle_law else kappa,
            "area": math.pi / math.sqrt(float(np.linalg.det(M))), "pi_roa_radius": disc_radius(np.array(c), M),
            "set": {"type": "ellipse", "center": list(c), "matrix": A},
            "equilibrium": {"enclosure": list(Z), "box": list(X)}, "boxes": len(rows), "verdicts": counts}
