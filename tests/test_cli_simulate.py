"""``herdkit simulate`` end to end through ``herdkit.cli.main``."""

import json
import subprocess
import sys

import numpy as np
import pytest

from herdkit.cli import main


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_contract(capsys):
    code, out, err = run_cli(capsys, "simulate", "--json", "--t-final", "60")
    assert code == 0 and err == ""
    obj = json.loads(out)  # exactly one object
    for key in ("status", "message", "kappa", "t_final", "final_radii", "final_psi", "final_pursuer_radius", "events"):
        assert key in obj
    assert obj["status"] == "completed" and obj["events"] == []
    assert f"{obj['final_radii'][0]:.4f}" == "0.4458" and f"{obj['final_pursuer_radius']:.3f}" == "1.149"
    assert obj["final_psi"][0] == pytest.approx(obj["final_psi"][1], abs=1e-7)


def test_negative_evader_coordinates_and_events(capsys):
    code, out, _ = run_cli(
        capsys, "simulate", "--k", "1", "--omega", "0.1", "--R", "2", "--k1", "0",
        "--evader", "-1.0,0.5", "--evader=0.2,-0.1", "--t-final", "40", "--json",
    )
    obj = json.loads(out)
    assert code == 0 and obj["status"] == "escaped"
    assert {e["kind"] for e in obj["events"]} == {"escape"}
    assert all(set(e) >= {"kind", "evader", "t"} for e in obj["events"])


def test_random_flock_is_reproducible(capsys):
    args = ["simulate", "--random", "5", "--seed", "3", "--t-final", "2", "--json"]
    a = json.loads(run_cli(capsys, *args)[1])
    b = json.loads(run_cli(capsys, *args)[1])
    assert a["final_radii"] == b["final_radii"] and len(a["final_radii"]) == 5
    c = json.loads(run_cli(capsys, *args[:4], "4", *args[5:])[1])
    assert c["final_radii"] != a["final_radii"]
    assert a["kappa"] <= 1.0  # uniform in the default disc of radius R/2


def test_evaders_file_and_outputs(tmp_path, capsys):
    csv = tmp_path / "flock.csv"
    csv.write_text("x,y\n0.7071,0.7071\n# a comment\n\n-0.3535,0.3535\n")
    out_npz, plot = tmp_path / "run.npz", tmp_path / "run.png"
    code, out, _ = run_cli(
        capsys, "simulate", "--evaders-file", str(csv), "--t-final", "3",
        "--out", str(out_npz), "--plot", str(plot), "--frame", "xy",
    )
    assert code == 0
    assert "status: completed" in out and "leader = evader 0" in out
    assert out_npz.exists() and (tmp_path / "run.json").exists() and plot.stat().st_size > 1000
    side = json.loads((tmp_path / "run.json").read_text())
    assert "--evaders-file" in side["command"]
    import herdkit as hk

    traj = hk.Trajectory.load(out_npz)
    np.testing.assert_allclose(traj.evaders[0], [[0.7071, 0.7071], [-0.3535, 0.3535]])


BAD = [
    (["--k", "nan"], "argument --k: expected a finite number, got 'nan'."),
    (["--omega", "0"], "argument --omega: expected a positive number, got '0'."),
    (["--R", "-2"], "argument --R: expected a positive number, got '-2'."),
    (["--k1", "-1"], "argument --k1: expected zero or a positive number, got '-1'."),
    (["--evader", "2,0"], "starts at the pursuer's start (R, 0)"),
    (["--evader", "1;2"], "argument --evader: expected X,Y with two finite numbers, got '1;2'."),
    (["--evader", "inf,0"], "argument --evader: expected X,Y with two finite numbers, got 'inf,0'."),
    (["--t-final", "0"], "argument --t-final: expected a positive number, got '0'."),
    (["--random", "0"], "argument --random: expected a positive integer, got '0'."),
    (["--radius", "1"], "`--radius` only applies with `--random N`"),
    (["--out", "/nonexistent-dir/x.npz"], "`--out`: folder '/nonexistent-dir' does not exist"),
    (["--out", "x.txt"], "`--out` must end in .npz"),
    (["--plot", "x.bmp"], "`--plot` must end in .png or .svg or .pdf"),
    (["--evader", "0.1,0.1", "--random", "3"], "not allowed with argument"),
]


@pytest.mark.parametrize("argv, message", BAD)
def test_bad_input_exit_2_one_sentence(argv, message, capsys):
    code, out, err = run_cli(capsys, "simulate", *argv)
    assert code == 2 and out == ""
    assert message.lower() in err.lower()
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "content, message",
    [
        ("1,2,3\n", "line 1: expected two columns x,y, got 3."),
        ("x,y\n0.1,abc\n", "line 2: expected two numbers x,y, got '0.1,abc'."),
        ("0.1,nan\n", "line 1: positions must be finite"),
        ("x,y\n", "holds no evader positions"),
    ],
)
def test_malformed_csv(tmp_path, capsys, content, message):
    f = tmp_path / "f.csv"
    f.write_text(content)
    out_npz = tmp_path / "never.npz"
    code, out, err = run_cli(capsys, "simulate", "--evaders-file", str(f), "--out", str(out_npz))
    assert code == 2 and message in err and out == ""
    assert not out_npz.exists()


def test_console_script_exit_status_and_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "herdkit", "simulate", "--evader", "2,0"],
        capture_output=True, text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("herdkit simulate: error:") and "Traceback" not in proc.stderr
    assert proc.stdout == ""
