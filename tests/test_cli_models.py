"""The command line's model options: --evader-law/--p/--length/--v-max, --feedback, --speed-limit,
--repulsion and --model FILE.toml (a custom law named module:function); bad input in one sentence."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

import herdkit as hk
from herdkit.cli import main
from herdkit.model import CustomLaw, Exponential, InversePower, Model, Pursuer, Repulsion, Saturated

PAPER_FLOCK = [[0.7071, 0.7071], [-0.3535, 0.3535]]  # herdkit simulate's default flock (the paper's Fig 10)


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    "argv, model",
    [
        ([], Model()),
        (["--evader-law", "inverse-power", "--p", "3"], Model(InversePower(p=3.0))),
        (["--evader-law", "exponential", "--k", "2", "--length", "0.7"], Model(Exponential(k=2.0, length=0.7))),
        (["--evader-law", "saturated", "--v-max", "0.6"], Model(Saturated(v_max=0.6))),
        (["--feedback", "farthest", "--speed-limit", "1.5"], Model(pursuer=Pursuer(feedback="farthest", speed_limit=1.5))),
        (["--repulsion", "0.01,2,0.3"], Model(repulsion=Repulsion(0.01, 2.0, 0.3))),
    ],
)
def test_simulate_options_build_the_model(capsys, argv, model):
    code, out, err = run(capsys, "simulate", *argv, "--t-final", "10", "--samples", "11", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert Model.from_dict(data["model"]) == model  # --json carries the model
    ref = hk.simulate(model, PAPER_FLOCK, 10.0, t_eval=np.linspace(0, 10, 11))
    np.testing.assert_allclose(data["final_radii"], ref.final_radii, rtol=0, atol=0)


def test_model_file_with_a_custom_law(tmp_path, monkeypatch, capsys):
    (tmp_path / "mylaws.py").write_text(textwrap.dedent("""
        def cubic(d, k):
            return k / d**3
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    f = tmp_path / "model.toml"
    f.write_text(textwrap.dedent("""
        [evader]
        law = "custom"
        function = "mylaws:cubic"
        params = [1.0]

        [pursuer]
        R = 2.0
        omega = 2.0
        k1 = 1.0
    """))
    code, out, err = run(capsys, "simulate", "--model", str(f), "--t-final", "10", "--samples", "11", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["model"]["evader"] == {"law": "custom", "function": "mylaws:cubic", "params": [1.0], "label": "cubic"}
    # the same numbers as the built-in inverse-power law with p = 3
    ref = hk.simulate(Model(InversePower(p=3.0)), PAPER_FLOCK, 10.0, t_eval=np.linspace(0, 10, 11))
    np.testing.assert_allclose(data["final_radii"], ref.final_radii, atol=1e-12)


def one_line_error(code, out, err, fragment):
    assert code == 2 and out == "" and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    assert fragment.lower() in err.lower(), err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--evader-law", "cubic"], "argument --evader-law: invalid choice: 'cubic'"),
        (["--p", "0"], "argument --p: expected a positive number, got '0'"),
        (["--length", "-1"], "argument --length: expected a positive number"),
        (["--v-max", "0"], "argument --v-max: expected a positive number"),
        (["--length", "2"], "`--length` does not apply to --evader-law inverse-power; it takes --p."),
        (["--evader-law", "exponential", "--p", "3"], "`--p` does not apply to --evader-law exponential"),
        (["--feedback", "nearest"], "argument --feedback: invalid choice: 'nearest'"),
        (["--speed-limit", "0"], "argument --speed-limit: expected a positive number"),
        (["--repulsion", "1,2"], "expected K_E,Q,CUTOFF with three positive numbers"),
        (["--repulsion", "1,2,-3"], "expected K_E,Q,CUTOFF with three positive numbers"),
        (["--model", "/nonexistent/model.toml"], "`--model`: cannot read '/nonexistent/model.toml'"),
    ],
)
def test_bad_model_options(capsys, argv, fragment):
    one_line_error(*run(capsys, "simulate", *argv, "--t-final", "1"), fragment)


@pytest.mark.parametrize(
    "toml, fragment",
    [
        ("[evader]\nlaw = 'cubic'\n", "unknown law 'cubic'; the laws are inverse-power, exponential, saturated, custom"),
        ("[evader]\nlaw = 'exponential'\np = 3\n", "unknown key 'p' for the exponential law"),
        ("[pursuer]\nspeed = 3\n", "unknown pursuer key 'speed'"),
        ("[pursuer]\nk1 = -1\n", "`--k1` must be zero or positive"),
        ("[whatever]\nx = 1\n", "unknown model key 'whatever'"),
        ("[evader\n", "is not valid TOML"),
        ("[evader]\nlaw = 'custom'\nfunction = 'no_such_module_xyz:f'\n", "module 'no_such_module_xyz' cannot be imported"),
        ("[evader]\nlaw = 'custom'\nfunction = 'math:nothing_here'\n", "module 'math' has no function 'nothing_here'"),
        ("[evader]\nlaw = 'custom'\nfunction = 'badlaws:negative'\n", "returns the speed -1.0 at d = 0.001"),
        ("[evader]\nlaw = 'custom'\nfunction = 'badlaws:uses_a_fraction'\n", "cannot be compiled with Numba"),
        ("[evader]\nlaw = 'custom'\nfunction = 'badlaws:infinite'\nparams = [0.0]\n", "returns the speed inf"),
    ],
)
def test_bad_model_files(capsys, tmp_path, monkeypatch, toml, fragment):
    (tmp_path / "badlaws.py").write_text(textwrap.dedent("""
        def negative(d):
            return -1.0

        import fractions

        def uses_a_fraction(d):
            return float(fractions.Fraction(d))

        def infinite(d, a):
            return 1.0 / a
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    f = tmp_path / "m.toml"
    f.write_text(toml)
    one_line_error(*run(capsys, "simulate", "--model", str(f), "--t-final", "1"), fragment)


def test_model_file_and_law_options_are_not_mixed(capsys, tmp_path):
    f = tmp_path / "m.toml"
    f.write_text("[pursuer]\nomega = 3.0\n")
    one_line_error(*run(capsys, "simulate", "--model", str(f), "--k1", "0", "--t-final", "1"),
                   "`--model` gives the whole model; drop `--k1`")
    code, out, err = run(capsys, "simulate", "--model", str(f), "--t-final", "1", "--samples", "3", "--json")
    assert code == 0 and json.loads(out)["model"]["pursuer"]["omega"] == 3.0


def test_custom_law_in_python():
    def hill(d, k, d0):
        return k / (1.0 + (d / d0) ** 4)

    law = CustomLaw(hill, (1.0, 0.5))
    assert float(law.speed(0.5)) == 0.5  # s(d0) = k / (1 + 1) = 1/2
    # s(d)/d from d^2: d = 0.5 gives 0.5 / 0.5; d = 1 gives (1 / (1 + 2^4)) / 1
    np.testing.assert_allclose(law.speed_over_distance(np.array([0.25, 1.0])), [1.0, 1 / 17], rtol=1e-15)


def test_negative_numbers_in_any_notation_are_values_not_options():
    # argparse alone takes -1e3 (scientific notation) and -inf for options: --extent -1e3 ... was "expected 4
    # arguments". Every herdkit parser reads them as values.
    from herdkit.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["basin", "--extent", "-1e0", "1e0", "-2E-1", "1", "--grid", "4"])
    assert list(args.extent) == [-1.0, 1.0, -0.2, 1.0]
    args = parser.parse_args(["simulate", "--evader", "0.5,0", "--t-final", "2"])
    assert args.t_final == 2.0
    # an option is still an option
    args = parser.parse_args(["basin", "--extent", "-.5", "0.5", "-5e-1", ".5", "--grid", "4"])
    assert list(args.extent) == [-0.5, 0.5, -0.5, 0.5] and args.grid == 4
