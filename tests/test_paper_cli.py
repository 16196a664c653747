"""``herdkit reproduce``: outputs, bad input (one sentence, exit 2, nothing written)."""

import json
import math

import pytest

from herdkit.cli import main

QUICK = ["--quick", "--only", "fig5,fig8a,fig10a"]


def run(capsys, *argv):
    code = main(["reproduce", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def leftovers(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(".")]


@pytest.fixture(scope="module")
def produced(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "paper"
    assert main(["reproduce", "--out", str(out), *QUICK]) == 0
    return out


def test_reproduce_writes_figures_numbers_and_reports(produced):
    files = sorted(p.name for p in (produced / "figures").iterdir())
    assert files == ["fig10a.png", "fig10a.svg", "fig5.png", "fig5.svg", "fig8a.png", "fig8a.svg"]
    from PIL import Image

    with Image.open(produced / "animations" / "fig10a.gif") as im:
        assert im.n_frames == 30  # quick
    doc = json.loads((produced / "numbers.json").read_text())
    assert doc["quality"] == "quick"
    import herdkit as hk

    eq = hk.equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa=math.hypot(0.7071, 0.7071))[0]
    by_id = {n["id"]: n for n in doc["numbers"]}
    assert by_id["fig8a.r_star"]["herdkit"] == eq.r and by_id["fig10b.psi_star"]["herdkit"] == eq.psi
    assert by_id["fig10b.psi_star"]["verdict"] == "differs" and by_id["fig8a.R_star"]["verdict"] == "reproduced"
    assert by_id["fig5.max"]["errata"] == "E15"
    assert {n["verdict"] for n in doc["numbers"]} <= {"reproduced", "differs"}
    assert doc["figures"]["fig8a"] == {"png": "figures/fig8a.png", "svg": "figures/fig8a.svg"}
    assert set(doc["figures"]) == {"fig5", "fig8a", "fig10a"}
    assert doc["figures"]["fig10a"]["gif"] == "animations/fig10a.gif"
    assert all(set(n["figures"]) & {"fig5", "fig8a", "fig10a"} for n in doc["numbers"])  # --only narrows the numbers
    md = (produced / "report.md").read_text()
    assert "![fig8a](figures/fig8a.png)" in md and "## Errata" in md and "E1." in md
    assert "### Fig 8(a): one evader" in md and "Paper label `singh8`" in md
    assert "numbered as in the arXiv version" in md and "issue" not in md.lower()
    html = (produced / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 3 and html.count("data:image/gif;base64,") == 1
    assert "imagesLoaded" in html and "issue" not in html.lower()
    assert 'src="figures/' not in html  # self-contained: no links to image files
    assert leftovers(produced.parent) == []
    assert oct(produced.stat().st_mode & 0o777) != oct(0o700)


def test_progress_goes_to_stderr(tmp_path, capsys):
    code, out, err = run(capsys, "--out", str(tmp_path / "r"), "--quick", "--only", "fig5")
    assert code == 0 and out == ""
    assert "[1/2] fig5" in err and "numbers.json" in err


def test_non_empty_folder_is_refused_without_force(produced, tmp_path, capsys):
    folder = tmp_path / "busy"
    folder.mkdir()
    (folder / "keep.txt").write_text("mine")
    code, out, err = run(capsys, "--out", str(folder), "--quick", "--only", "fig5")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "--force" in err and "Traceback" not in err
    assert [p.name for p in folder.iterdir()] == ["keep.txt"] and leftovers(tmp_path) == []
    code, _, _ = run(capsys, "--out", str(folder), "--quick", "--only", "fig5", "--force")
    assert code == 0 and not (folder / "keep.txt").exists() and (folder / "report.html").exists()
    assert leftovers(tmp_path) == []


def test_unknown_figure_name_is_refused(tmp_path, capsys):
    code, out, err = run(capsys, "--out", str(tmp_path / "r"), "--only", "fig5,fig99")
    assert code == 2 and "fig99" in err and "fig5" in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
    # the names before the arXiv numbering are gone (0.x API): refused, naming the figures
    for old in ("cubic", "cos_sin2", "singh17", "fig12", "fig8"):
        code, out, err = run(capsys, "--out", str(tmp_path / "r"), "--only", old)
        assert code == 2 and repr(old) in err and "fig8a" in err and err.count("\n") == 1


def test_unwritable_or_missing_folder_is_refused(tmp_path, capsys):
    code, _, err = run(capsys, "--out", "/sys/herdkit-reproduce-test", "--quick", "--only", "fig5")
    assert code == 2 and "cannot write" in err and err.count("\n") == 1
    code, _, err = run(capsys, "--out", str(tmp_path / "no" / "such" / "dir"), "--quick")
    assert code == 2 and "does not exist" in err
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = run(capsys, "--out", str(f), "--quick")
    assert code == 2 and "is a file" in err


def test_a_crash_midway_leaves_nothing(tmp_path, monkeypatch):
    import herdkit.paper.numbers as numbers
    from herdkit.paper import reproduce as rep

    def boom(**kw):
        raise RuntimeError("simulated failure")

    monkeypatch.setattr(numbers, "numbers_document", boom)
    with pytest.raises(RuntimeError):
        rep.reproduce(tmp_path / "r", only="fig5", quality="quick", progress=None)
    assert list(tmp_path.iterdir()) == []


def test_a_failing_figure_is_reported_and_the_rest_written(tmp_path, monkeypatch, capsys):
    from herdkit.paper import FIGURES

    spec = FIGURES["fig8a"]

    def boom(**kw):
        raise ValueError("the optimiser did not converge")

    monkeypatch.setitem(FIGURES, "fig8a", type(spec)(**{**spec.__dict__, "make": boom}))
    code, out, err = run(capsys, "--out", str(tmp_path / "r"), "--quick", "--only", "fig5,fig8a")
    assert code == 1 and "fig8a: FAILED" in err and "could not be computed (fig8a)" in err
    res = tmp_path / "r"
    assert sorted(p.name for p in (res / "figures").iterdir()) == ["fig5.png", "fig5.svg"]
    assert "the optimiser did not converge" in (res / "report.md").read_text()
    doc = json.loads((res / "numbers.json").read_text())
    assert "not_reproduced" in doc["figures"]["fig8a"]


def test_the_certified_section_writes_its_figure_certificates_and_report_text(tmp_path, monkeypatch, capsys):
    # the section's wiring, with the circle law's certified ellipse alone (about 1 s) in place of the three panels
    # (their science: tests/test_certify_*.py; the whole section: the slow test below and herdkit reproduce)
    from matplotlib.figure import Figure

    import herdkit as hk
    import herdkit.paper.certified as C
    from herdkit.certify import largest_certified_ellipse, plot_certificate
    from herdkit.paper import reproduce as R
    from herdkit.paper._common import quality_of
    from herdkit.paper.report import write_report_html, write_report_md

    def one_panel(*, grid):
        fig = Figure()
        ax = fig.subplots()
        ell = largest_certified_ellipse(hk.HerdingParams(**C.CIRCLE))
        plot_certificate(ell, ax)
        return fig, {"circle: ellipse area": ell.area}, {"circle_ellipse": ell}

    monkeypatch.setattr(C, "certified_figure", one_panel)
    (tmp_path / "figures").mkdir()
    said = []
    entry = R._certified_section(tmp_path, quality_of("quick"), said.append, 14, 15)
    assert entry["files"] == {"png": "figures/certified.png", "svg": "figures/certified.svg"}
    assert entry["certificates"] == {"circle_ellipse": "certificates/circle_ellipse.json"}
    assert entry["values"]["circle: ellipse area"] == pytest.approx(0.9627, abs=5e-4)  # the proved ellipse's area
    assert said and said[0].startswith("[14/15] certified regions of attraction: figures/certified.png")
    # the file alone re-verifies
    assert main(["certify", "--check", str(tmp_path / "certificates" / "circle_ellipse.json")]) == 0
    assert "valid" in capsys.readouterr().out
    ctx = {"command": "herdkit reproduce", "version": hk.__version__, "quality": "quick", "seconds": 1.0,
           "numbers": {"counts": {"reproduced": 0, "differs": 0}, "numbers": []}, "figures": [], "errata": "",
           "beyond": [entry]}
    write_report_md(tmp_path / "report.md", ctx)
    write_report_html(tmp_path / "report.html", ctx, tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert "## Beyond the paper: certified regions of attraction" in md
    assert "![certified](figures/certified.png)" in md and "`certificates/circle_ellipse.json`" in md
    html = (tmp_path / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 1 and "certificates/circle_ellipse.json" in html
    # a failure is the section's message, and leaves no file
    monkeypatch.setattr(C, "certified_figure", lambda *, grid: 1 / 0)
    for f in (tmp_path / "figures").iterdir():
        f.unlink()
    bad = R._certified_section(tmp_path, quality_of("quick"), said.append, 14, 15)
    assert bad["files"] is None and bad["missing"].startswith("computing it failed: ZeroDivisionError")
    assert list((tmp_path / "figures").iterdir()) == []


@pytest.mark.slow
def test_the_certified_figure_proves_the_three_examples():
    # the numbers the certificates reach (tests/test_certify_*.py prove each of them too): circle law polygon >= 95 %
    # of the exact 7.9572 with PI-ROA radius >= 1.30 (exact 1.3697); the spiral leader's circle r = kappa proved; the
    # settled follower's polygon >= 95 % of its exact basin
    from herdkit.paper.certified import certified_figure

    _, v, certs = certified_figure(grid=60)
    assert v["circle: polygon certified"] and v["circle: polygon share of the exact basin"] >= 0.95
    assert v["circle: polygon PI-ROA radius"] >= 1.30
    assert v["spiral: every start on r = κ proved to converge"] and not v["spiral: ellipse contains r = κ"]
    assert v["follower: polygon share of the exact basin"] >= 0.95
    assert set(certs) == {f"{a}_{b}" for a in ("circle", "spiral", "follower") for b in ("polygon", "ellipse")}
