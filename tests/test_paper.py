"""herdkit.paper: figure functions draw the library's values; numbers.json; herdkit reproduce."""

import json
import math

import numpy as np
import pytest

import herdkit as hk
from herdkit.equilibria import circle_roots_trigonometric, equilibria, follower_equilibria
from herdkit.paper import FIGURES, circle, spiral, theory
from herdkit.paper._common import CIRCLE_STARTS, LEADER_START
from herdkit.paper.numbers import numbers_document, verdict_for_printed
from herdkit.plotting import artists_by_gid


def circle_radius(line):
    r = np.hypot(line.get_xdata(), line.get_ydata())
    assert np.ptp(r) < 1e-9 * max(1.0, r.max())  # a circle about the target
    return float(r.mean())


def point(line):
    return float(line.get_xdata()[0]), float(line.get_ydata()[0])


KAPPA = math.hypot(*LEADER_START)


@pytest.mark.parametrize("name, omega", [("_fig5", 2.0), ("_fig6", 5.0), ("_fig8", 2.0)])
def test_xy_figures_draw_the_computed_limit_circles(name, omega):
    fig, values = getattr(spiral, name)(quality="quick")
    eq = equilibria(hk.HerdingParams(1.0, omega, 2.0, 1.0), kappa=KAPPA)[0]
    art = artists_by_gid(fig)
    assert circle_radius(art["circle:r*"]) == pytest.approx(eq.r, rel=1e-12)
    assert circle_radius(art["circle:R*"]) == pytest.approx(eq.pursuer_radius, rel=1e-12)
    assert values["r*"] == eq.r and values["R*"] == eq.pursuer_radius
    # the simulation agrees with the theory the circles come from
    assert np.allclose(values["sim_final_r"], eq.r, atol=1e-7)
    assert values["sim_final_pursuer_radius"] == pytest.approx(eq.pursuer_radius, abs=1e-7)


def test_rotating_frame_figures_mark_the_equilibria():
    fig, values = spiral._fig7(quality="quick")
    art = artists_by_gid(fig)
    for omega in (2.0, 5.0):
        eq = equilibria(hk.HerdingParams(1.0, omega, 2.0, 1.0), kappa=KAPPA)[0]
        assert point(art[f"point:omega={omega:g}:eq:common"]) == pytest.approx((eq.u, eq.v), abs=1e-12)
        assert point(art[f"point:omega={omega:g}:R*"]) == pytest.approx((eq.pursuer_radius, 0.0), abs=1e-12)
        assert circle_radius(art[f"circle:omega={omega:g}:r*"]) == pytest.approx(eq.r, rel=1e-12)
    fig9, values9 = spiral._fig9(quality="quick")
    art = artists_by_gid(fig9)
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    eq = equilibria(p, kappa=KAPPA)[0]
    saddle = [e for e in follower_equilibria(p, leader=eq) if e.label == "follower"][0]
    assert point(art["point:eq:common"]) == pytest.approx((eq.u, eq.v), abs=1e-12)
    assert point(art["point:eq:follower-saddle"]) == pytest.approx((saddle.u, saddle.v), abs=1e-12)
    # both evaders of Fig 9 converge to the common equilibrium (Theorem 13)
    assert np.allclose(values9["sim_final_r"], eq.r, atol=1e-7)
    assert np.allclose(values9["sim_final_psi"], eq.psi, atol=1e-7)


def test_circle_law_figures_draw_r_s1_r_s2_and_the_pursuer_circle():
    p = hk.HerdingParams(1.0, circle.OMEGA, 2.0, 0.0)
    eqs = {e.label: e for e in equilibria(p)}
    fig, values = circle._fig10(quality="quick")
    art = artists_by_gid(fig)
    assert circle_radius(art["circle:r_s2"]) == pytest.approx(eqs["r_s2"].r, rel=1e-12)
    assert circle_radius(art["circle:r_s1"]) == pytest.approx(eqs["r_s1"].r, rel=1e-12)
    assert circle_radius(art["circle:pursuer"]) == pytest.approx(p.R, rel=1e-12)
    assert values["starts"] == [list(s) for s in CIRCLE_STARTS]
    assert np.allclose(values["sim_final_r"], eqs["r_s2"].r, atol=1e-4)  # slow focus: Re λ = -0.064
    fig11, _ = circle._fig11(quality="quick")
    art = artists_by_gid(fig11)
    assert point(art["point:eq:r_s2"]) == pytest.approx(tuple(eqs["r_s2"].uv), abs=1e-12)
    assert point(art["point:eq:r_s1"]) == pytest.approx(tuple(eqs["r_s1"].uv), abs=1e-12)
    fig17, _ = theory._fig_singh17(quality="quick")
    art = artists_by_gid(fig17)
    for label in ("r_s1", "r_s2"):
        assert circle_radius(art[f"circle:{label}"]) == pytest.approx(eqs[label].r, rel=1e-12)
        assert point(art[f"point:eq:{label}"]) == pytest.approx(tuple(eqs[label].uv), abs=1e-12)
    assert circle_radius(art["circle:pursuer"]) == pytest.approx(p.R, rel=1e-12)


def test_cos_sin2_and_cubic_figures_use_computed_roots_and_extrema():
    fig, values = theory._fig_cos_sin2()
    art = artists_by_gid(fig)
    assert art["hline:bound+"].get_ydata()[0] == pytest.approx(2 / (3 * math.sqrt(3)), rel=1e-12)
    assert values["max_cos_sin2"] == pytest.approx(2 / (3 * math.sqrt(3)), rel=1e-12)
    for omega in (1.0, 2.0):
        eqs = {e.label: e for e in equilibria(hk.HerdingParams(1.0, omega, 2.0, 0.0))}
        ratio = 1.0 / (omega * 8.0)
        assert art[f"hline:ratio:omega={omega:g}"].get_ydata()[0] == pytest.approx(ratio)
        for label, e in eqs.items():
            x, y = point(art[f"point:psi:{label}:omega={omega:g}"])
            assert x == e.psi and math.cos(x) * math.sin(x) ** 2 == pytest.approx(y, rel=1e-10)
    fig, values = theory._fig_cubic(omega=2.0)
    art = artists_by_gid(fig)
    roots = circle_roots_trigonometric(hk.HerdingParams(1.0, 2.0, 2.0, 0.0))
    for name, root in zip(("r_s1", "r_s2", "r_s3"), roots):
        assert point(art[f"point:root:{name}"]) == (pytest.approx(root, rel=1e-12), 0.0)
    assert point(art["point:min"])[0] == pytest.approx(2 / math.sqrt(3), rel=1e-8)  # R/√3, found numerically
    assert point(art["point:max"])[0] == pytest.approx(-2 / math.sqrt(3), rel=1e-8)


def test_fig3_draws_the_basin_and_the_computed_pursuer_circle():
    fig, values = FIGURES["fig3"].make(quality="quick")
    eq = equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 1.0), kappa=1.0)[0]
    art = artists_by_gid(fig)
    assert circle_radius(art["circle:R*"]) == pytest.approx(eq.pursuer_radius, rel=1e-12)
    assert point(art["point:eq:common"]) == pytest.approx((eq.u, eq.v), abs=1e-12)
    assert 0.0 < values["basin_fraction"] < 1.0
    assert values["follower_final_r"] == pytest.approx(eq.r, abs=1e-5)  # the drawn follower is in S^i


def test_public_figure_functions_return_figures_and_accept_ax():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    assert theory.fig_cubic(ax=ax) is fig
    assert theory.fig_cos_sin2() is not fig


# ------------------------------------------------------------------ numbers

@pytest.fixture(scope="module")
def numbers():
    return numbers_document(quality="quick")


def test_every_paper_number_has_a_verdict_and_differences_have_reasons(numbers):
    entries = numbers["numbers"]
    assert len({e["id"] for e in entries}) == len(entries)
    for e in entries:
        assert e["verdict"] in ("reproduced", "differs")
        if e["verdict"] == "differs":
            assert e["reason"] and e["errata"]
        if e["kind"] != "claim":
            assert e["difference"] == pytest.approx(e["herdkit"] - e["paper"])
    printed = {e["printed"] for e in entries if e["kind"] == "stated"}
    # every decimal number printed in the paper's results
    assert {"0.4458", "1.149", "0.2434", "0.9385", "1.1728", "1.15", "0.2541", "1.4434"} <= printed
    assert numbers["counts"]["reproduced"] + numbers["counts"]["differs"] == len(entries)
    json.dumps(numbers, allow_nan=False)


def test_numbers_match_equilibria_and_simulation(numbers):
    by_id = {e["id"]: e for e in numbers["numbers"]}
    p2 = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    eq = equilibria(p2, kappa=KAPPA)[0]
    assert by_id["fig5.r_star"]["herdkit"] == eq.r and by_id["fig5.R_star"]["herdkit"] == eq.pursuer_radius
    traj = hk.simulate(p2, [LEADER_START], 60.0)
    assert by_id["fig5.r_star"]["simulated"] == pytest.approx(float(traj.final_radii[0]), abs=1e-8)
    assert by_id["fig5.r_star"]["verdict"] == "reproduced"
    # errata E1 and E2 as verdicts
    assert by_id["fig9.psi_star"]["verdict"] == "differs" and by_id["fig9.psi_star"]["errata"] == "E1"
    assert f"{by_id['fig9.psi_star']['herdkit']:.4f}" == "1.1724"
    s2 = {e.label: e for e in equilibria(hk.HerdingParams(1.0, 2.0, 2.0, 0.0))}["r_s2"]
    assert by_id["fig11.r_s2"]["herdkit"] == s2.r and by_id["fig11.r_s2"]["verdict"] == "differs"
    assert by_id["fig11.r_s2.omega1"]["verdict"] == "reproduced"
    assert by_id["cubic.max"]["verdict"] == "differs"  # y(-R/√3) = 2R³/(3√3) + k/ω
    assert by_id["cubic.max"]["herdkit"] == pytest.approx(2 * 8 / (3 * math.sqrt(3)) + 0.5, rel=1e-9)


def test_printed_digits_rule():
    assert verdict_for_printed(0.445787, "0.4458")
    assert not verdict_for_printed(1.172381, "1.1728")
    assert verdict_for_printed(1.149055, "1.15")


def test_fig4_and_fig12_draw_the_roa_library_results():
    from herdkit.paper import roa
    from herdkit.roa.lyapunov import kappa_upper_bound, pi_roa_radius
    from herdkit.roa.manifold import circle_basin_boundary

    fig, values = roa._fig4(quality="quick")
    art = artists_by_gid(fig)
    p = hk.HerdingParams(1.0, 2.0, 2.0, 1.0)
    assert circle_radius(art["circle:c"]) == pytest.approx(kappa_upper_bound(p), rel=1e-12)
    eq = equilibria(p, kappa=1.0)[0]
    assert point(art["point:eq:common"]) == pytest.approx((eq.u, eq.v), abs=1e-12)
    ell = roa._ellipse(2.0, 1.0, 1.0, "quick")
    assert values["omega0_1_area"] == ell.area and values["omega0_1_verified"]
    assert not values["omega0_1_contains_R(1)"]  # errata E13
    assert values["brute_force_S_area"] > values["S_hat_area"]

    fig, values = roa._fig12(quality="quick")
    art = artists_by_gid(fig)
    ell = roa.omega_s(1.0, "quick")
    assert circle_radius(art["circle:pi-roa"]) == pytest.approx(pi_roa_radius(ell), rel=1e-12)
    exact = circle_basin_boundary(hk.HerdingParams(1.0, 1.0, 2.0, 0.0))
    assert circle_radius(art["circle:exact-pi-roa"]) == pytest.approx(exact.pi_roa_radius, rel=1e-9)
    fig17, _ = theory._fig_singh17(quality="quick")
    b = artists_by_gid(fig17)["ellipse:omega_s"]
    pts = np.stack([b.get_xdata(), b.get_ydata()], axis=-1)
    w = pts - ell.center
    assert np.allclose(np.einsum("ni,ij,nj->n", w, ell.A, w), 1.0)  # the drawn curve is Ω_s's boundary


def test_report_reads_docs_errata():
    """Editable or not, the report's errata are docs/errata.md (the wheel force-includes it)."""
    from pathlib import Path

    from herdkit.paper.report import errata_text

    docs = Path(__file__).resolve().parents[1] / "docs" / "errata.md"
    assert errata_text() == docs.read_text(encoding="utf-8")