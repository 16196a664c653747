#!/usr/bin/env python3
"""Regenerate the README gallery and the paper-vs-herdkit table.

    python scripts/make_gallery.py            # default quality, a few minutes on 2 cores
    python scripts/make_gallery.py --quick    # coarse, for a fast look

Runs ``herdkit reproduce`` into a temporary folder, writes small PNGs to
``docs/gallery/``, rewrites the README between the ``<!-- gallery:start/end -->`` and
``<!-- numbers:start/end -->`` markers.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GALLERY = ROOT / "docs" / "gallery"
THUMB_WIDTH = 560


def _thumb(src: Path, dst: Path) -> None:
    from PIL import Image

    with Image.open(src) as im:
        im = im.convert("RGB")
        if im.width > THUMB_WIDTH:
            im = im.resize((THUMB_WIDTH, round(im.height * THUMB_WIDTH / im.width)), Image.LANCZOS)
        im.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)


def _replace(text: str, marker: str, body: str) -> str:
    pattern = re.compile(rf"(<!-- {marker}:start -->\n).*?(<!-- {marker}:end -->)", re.S)
    if not pattern.search(text):
        raise SystemExit(f"README.md lacks the <!-- {marker}:start --> ... <!-- {marker}:end --> markers.")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), text)


def numbers_table(numbers: list[dict]) -> str:
    rows = ["| number | where | paper | herdkit | verdict |", "|---|---|---|---|---|"]
    for n in numbers:
        n = {k: (v.replace("|", "\\|") if isinstance(v, str) else v) for k, v in n.items()}
        paper = n["printed"] if n["kind"] == "stated" else (f"{n['printed']} = {n['paper']:.6g}" if n["paper"] is not None else n["printed"])
        ours = "—" if n["herdkit"] is None else f"{n['herdkit']:.6g}"
        if n["kind"] == "claim":
            ours = "holds" if n["verdict"] == "reproduced" else "does not hold"
        verdict = n["verdict"] + (f" ({n['errata']})" if n["verdict"] == "differs" and n.get("errata") else "")
        rows.append(f"| `{n['id']}` — {n['quantity']} | {n['where']} | {paper} | {ours} | **{verdict}** |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarse settings (fast; not for committing)")
    args = ap.parse_args(argv)
    from herdkit.paper import FIGURES
    from herdkit.paper.reproduce import reproduce

    with tempfile.TemporaryDirectory() as tmp:
        res = reproduce(Path(tmp) / "paper", quality="quick" if args.quick else "default",
                        command="python scripts/make_gallery.py" + (" --quick" if args.quick else ""))
        GALLERY.mkdir(parents=True, exist_ok=True)
        for old in GALLERY.glob("*.png"):
            old.unlink()
        for name, files in res.figures.items():
            _thumb(res.out / files["png"], GALLERY / f"{name}.png")
    cells = []
    for name, spec in FIGURES.items():
        if name in res.figures:
            cells.append(f'<a href="docs/gallery/{name}.png"><img src="docs/gallery/{name}.png" width="260" '
                         f'alt="{spec.title}" title="{spec.title}"></a>')
    gallery = "\n".join(cells) + "\n\n" + " · ".join(f"**{n}**: {FIGURES[n].title}" for n in res.figures)
    if res.missing:
        gallery += "\n\nNot yet reproduced: " + "; ".join(f"{n} ({why})" for n, why in res.missing.items())
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    readme = _replace(readme, "gallery", gallery)
    c = res.numbers["counts"]
    table = f"{c['reproduced']} reproduced, {c['differs']} differ.\n\n" + numbers_table(res.numbers["numbers"])
    readme = _replace(readme, "numbers", table)
    (ROOT / "README.md").write_text(readme, encoding="utf-8")
    size = sum(p.stat().st_size for p in GALLERY.glob("*.png"))
    print(f"gallery: {len(res.figures)} PNGs in docs/gallery/ ({size / 1024:.0f} KiB); README tables updated", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
