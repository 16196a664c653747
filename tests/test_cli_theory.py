"""``herdkit equilibrium`` and ``herdkit design``: the JSON contract, human output, bad input."""

import json
import math

import pytest

from herdkit.cli import main

EQ_KEYS = {"r", "psi", "u", "v", "pursuer_radius", "eigenvalues", "follower_eigenvalues", "kind", "rate"}


def run_json(capsys, argv):
    status = main(argv)
    out, err = capsys.readouterr()
    assert status == 0, err
    assert err == ""
    assert out.count("\n") == 1  # exactly one object on stdout
    return json.loads(out)


def run_error(capsys, argv):
    status = main(argv)
    out, err = capsys.readouterr()
    assert status == 2
    assert out == ""
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1
    return lines[0]


def test_equilibrium_json_spiral(capsys):
    d = run_json(capsys, ["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--k1", "1", "--kappa", "1", "--json"])
    assert {"params", "kappa", "conditions", "equilibria"} <= set(d)
    assert d["params"] == {"k": 1.0, "omega": 2.0, "R": 2.0, "k1": 1.0}
    assert d["kappa"] == 1.0
    assert set(d["conditions"]) == {"spiral_gain", "kappa_bound", "circle_existence"}
    for c in d["conditions"].values():
        assert {"value", "bound", "holds"} <= set(c)
    assert d["conditions"]["spiral_gain"]["holds"] is True
    (eq,) = d["equilibria"]
    assert EQ_KEYS <= set(eq)
    assert eq["r"] == pytest.approx(0.4457929926, abs=1e-9)
    assert eq["pursuer_radius"] == pytest.approx(1.1490553536, abs=1e-9)
    assert eq["kind"] == "stable" and eq["rate"] > 0
    assert all(len(pair) == 2 for pair in eq["eigenvalues"] + eq["follower_eigenvalues"])
    re, im = eq["eigenvalues"][0]
    assert re == pytest.approx(-0.6085846, abs=1e-6) and abs(im) == pytest.approx(2.5318741, abs=1e-6)
    assert eq["follower_eigenvalues"] != eq["eigenvalues"]
    assert eq["rate"] == pytest.approx(-re)


def test_equilibrium_json_circle(capsys):
    d = run_json(capsys, ["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--k1", "0", "--json"])
    assert d["kappa"] is None
    assert [e["kind"] for e in d["equilibria"]] == ["stable", "saddle"]
    assert d["equilibria"][0]["r"] < 2 / math.sqrt(3) < d["equilibria"][1]["r"]
    for e in d["equilibria"]:
        assert EQ_KEYS <= set(e)
        assert e["eigenvalues"] == e["follower_eigenvalues"]
        assert e["pursuer_radius"] == 2.0


def test_equilibrium_json_none_with_reason(capsys):
    d = run_json(capsys, ["equilibrium", "--k", "1", "--omega", "0.1", "--R", "2", "--k1", "0", "--json"])
    assert d["equilibria"] == []
    assert "2/(3 sqrt 3)" in d["reason"]
    assert d["conditions"]["circle_existence"]["holds"] is False


def test_equilibrium_outside_every_condition_is_reported(capsys):
    d = run_json(capsys, ["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--k1", "0.1", "--kappa", "1", "--json"])
    assert not d["conditions"]["spiral_gain"]["holds"] and not d["conditions"]["kappa_bound"]["holds"]
    assert [e["kind"] for e in d["equilibria"]] == ["stable", "saddle", "stable"]


def test_equilibrium_human(capsys):
    assert main(["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--k1", "1", "--kappa", "1"]) == 0
    out = capsys.readouterr().out
    assert "spiral law" in out and "r* = 0.445793" in out and "stable" in out and "holds" in out
    assert main(["equilibrium", "--k", "1", "--omega", "0.1", "--R", "2", "--k1", "0"]) == 0
    out = capsys.readouterr().out
    assert "No equilibrium" in out and "FAILS" in out


def test_equilibrium_defaults_are_the_paper_example(capsys):
    # no option at all: k = 1, omega = 2, R = 2, k1 = 1, kappa = 1 (herdkit.params.PAPER_EXAMPLE, DEFAULT_KAPPA)
    d = run_json(capsys, ["equilibrium", "--json"])
    explicit = run_json(capsys, ["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--k1", "1", "--kappa", "1",
                                 "--json"])
    assert d == explicit and d["kappa"] == 1.0
    msg = run_error(capsys, ["equilibrium", "--k1", "0", "--kappa", "1"])
    assert "`--kappa` only applies to the spiral law" in msg


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--k1", "-1", "--kappa", "1"], "--k1"),
        (["equilibrium", "--k", "0", "--omega", "2", "--R", "2"], "--k"),
        (["equilibrium", "--k", "1", "--omega", "2", "--R", "2", "--kappa", "-1"], "--kappa"),
        (["equilibrium", "--kappa", "1e300"], "`--kappa` = 1e+300 is beyond what double precision resolves"),
    ],
)
def test_equilibrium_bad_input(capsys, argv, fragment):
    status = None
    try:
        status = main(argv)
    except SystemExit as exc:  # argparse errors exit 2 with one line
        status = exc.code
    out, err = capsys.readouterr()
    assert status == 2 and out == "" and "Traceback" not in err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_design_json_circle(capsys):
    d = run_json(capsys, ["design", "--k", "1", "--R", "2", "--k1", "0", "--radius", "0.2541", "--json"])
    assert d["omega"] == pytest.approx(1.0, rel=1e-4)
    assert {"omega", "pursuer_speed", "kind", "rate", "pursuer_radius", "psi"} <= set(d)
    assert d["kind"] == "stable"
    assert d["pursuer_speed"] == pytest.approx(2.0 * d["omega"])


def test_design_json_spiral_with_simulation(capsys):
    d = run_json(
        capsys,
        ["design", "--k", "1", "--R", "2", "--k1", "1", "--radius", "0.3", "--evader", "0.7071,0.7071",
         "--evader", "-0.3535,0.3535", "--t-final", "60", "--json"],
    )
    assert d["kappa"] == pytest.approx(math.hypot(0.7071, 0.7071))
    sim = d["simulation"]
    assert sim["status"] == "completed"
    assert sim["final_radii"] == pytest.approx([0.3, 0.3], abs=1e-6)
    assert sim["max_speed"] > sim["limit_speed"] == pytest.approx(d["pursuer_speed"])


def test_design_rate(capsys):
    d = run_json(capsys, ["design", "--k", "1", "--k1", "0", "--radius", "0.1", "--rate", "50", "--json"])
    assert d["rate"] == pytest.approx(50.0, rel=1e-8)
    assert len(d["alternatives"]) == 2 and d["max_rate"] == pytest.approx(4 / 27 / 1e-3)
    assert main(["design", "--k", "1", "--k1", "0", "--radius", "0.1", "--rate", "50"]) == 0
    assert "largest rate reachable" in capsys.readouterr().out


def test_design_human(capsys):
    assert main(["design", "--k", "1", "--R", "2", "--k1", "1", "--kappa", "1", "--radius", "0.4457929926389133"]) == 0
    out = capsys.readouterr().out
    assert "omega = 2" in out and "R* omega" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["design", "--radius", "0.3", "--rate", "1"], "`--rate` applies to the circle law only: add --k1 0"),
        (["design", "--radius", "0.3", "--omega", "2"], "`--omega` is what herdkit design computes; drop it."),
        (["design", "--k", "1", "--R", "0.5", "--k1", "0.1", "--kappa", "0.1", "--radius", "3"], "no omega places"),
        (["design", "--k", "1", "--R", "2", "--k1", "0", "--radius", "1.5"], "saddle r_s1"),
        (["design", "--k", "1", "--k1", "0", "--radius", "0.1", "--rate", "500"], "not reachable"),
        (["design", "--k", "1", "--R", "2", "--k1", "0", "--radius", "0.1", "--rate", "5"], "drop --R"),
        (["design", "--k", "1", "--R", "2", "--k1", "1", "--kappa", "1", "--radius", "0.3", "--evader", "0.7071,0.7071"],
         "`--kappa` is the flock's own with --evader"),
    ],
)
def test_design_bad_input(capsys, argv, fragment):
    msg = run_error(capsys, argv)
    assert fragment in msg
