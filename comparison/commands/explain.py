"""``spacer-xcheck explain``: the lumped system, the table a student checks by hand."""

from __future__ import annotations

import argparse

import numpy as np

from comparison.commands.common import add_scene_arguments, scene_from_args
from reference.conductors import line_label, tensions_in_rts
from reference.frame_system import FrameSystem, build_frame
from reference.lumping import LumpedSystem, lump
from reference.lumping_summary import cubic_fit_error, damping_ratios
from reference.ode import cable_transverse_law


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("explain", help="print the lumped system of a scene",
                       description=__doc__.splitlines()[0])
    add_scene_arguments(p)
    p.set_defaults(func=main)


def format_system(s: LumpedSystem) -> str:
    """Human-readable table of every lumped constant (units in brackets)."""
    sc = s.scene
    rts_iced, rts_bare = tensions_in_rts(s)
    out = [f"{line_label(sc)}: {sc.bundle} bundle ({s.n} subconductors, {s.n_dof} DOF), ice "
           f"{sc['ice.thickness'] * 1000:g} mm, subconductor {s.shed_index + 1} sheds",
           "",
           "cable statics                     iced          bare",
           f"  tension H [N]            {s.iced.tension:>12.1f}  {s.bare.tension:>12.1f}",
           f"  tension [% RTS]          {rts_iced:>12.1f}  {rts_bare:>12.1f}",
           f"  sag f [m]                {s.iced.sag:>12.4f}  {s.bare.sag:>12.4f}",
           f"  mass per length [kg/m]   {s.iced.mass_per_length:>12.4f}  {s.bare.mass_per_length:>12.4f}",
           *_catenary_lines(s),
           f"  sag difference Delta f [m] {s.sag_difference:.4f};  fit half range R [m] "
           f"{s.fit_half_range:.4f};  cable law: {s.cable_law}",
           _transverse_line(s),
           "  cubic fit's force error over [-Delta f, +Delta f] (max |fit - exact| / max |exact|): "
           + ", ".join(f"{name} {_percent(err)}" for name, err in cubic_fit_error(s).items()),
           "",
           "  i  state    m [kg]    c_x [N/m]   k_z0 [N/m]   a1 [N/m]   a2 [N/m^2]  a3 [N/m^3]"
           "   d1 [Ns/m]  d2 [kg/m]  X [m]   Z [m]"]
    for i in range(s.n):
        a1, a2, a3 = s.cable_poly[i]
        out.append(f"  {i + 1}  {_state(s, i)}  {s.mass[i]:>9.2f}  {s.transverse_stiffness[i]:>10.1f}  "
                   f"{s.small_load_stiffness[i]:>10.1f}  {a1:>10.1f}  {a2:>10.1f}  {a3:>10.2f}  "
                   f"{s.structural_damping[i]:>10.1f}  {s.aero_damping[i]:>8.3f}  "
                   f"{s.nominal_x[i]:>5.3f}  {s.nominal_z[i]:>5.3f}")
    ratio_x, ratio_z = damping_ratios(s)
    out += ["",
            f"damping ratio of each lumped mass, d1/(2 sqrt(k m)), cable damping reading: "
            f"{sc['model.cable_damping']}",
            "  i  state   x (k = c_x)   z (k = k_z0)"]
    out += [f"  {i + 1}  {_state(s, i)}  {_percent(ratio_x[i]):>11}  {_percent(ratio_z[i]):>12}"
            for i in range(s.n)]
    out += ["",
            "spacer members (i-j, rest length [m]): " + ", ".join(
                f"{i + 1}-{j + 1} {l:.4f}" for (i, j), l in zip(s.members, s.rest_length)),
            f"  c_s = {s.spacer_stiffness:.4g} N/m, c_s3 = {s.spacer_cubic:.4g} N/m^3, "
            f"c_s0 = {s.spacer_offset:.4g} N, Delta l_0 = {s.critical_elongation:g} m, "
            f"d_s = {s.spacer_damping:.1f} N s/m",
            f"initial state: z_{s.shed_index + 1} = +{s.sag_difference:.4f} m "
            "(the bare cable released from the iced position), all else zero"]
    return "\n".join(out)


def _transverse_line(s: LumpedSystem) -> str:
    # Which transverse law acts (docs/model.md §4); for the exact one, its slope at the static
    # state (x = 0) next to c_x = 4H/L, which it must equal.
    if s.transverse_states is None:
        return "  transverse law: linear, F_cx = -c_x x (model.transverse_law = linear)"
    _, slope = cable_transverse_law(s, np.zeros(s.n))
    rows = {_state(s, i): (slope[i], s.transverse_stiffness[i]) for i in range(s.n)}
    return ("  transverse law: exact P_x(x) (model.transverse_law = exact); its slope at the "
            "static state [N/m]: " + ", ".join(f"{name} {k:.1f} (c_x {c:.1f})"
                                              for name, (k, c) in rows.items()))


def _catenary_lines(s: LumpedSystem) -> list[str]:
    if s.iced.unstretched_length is None:  # parabolic statics
        return []
    return [f"  unstretched length [m]   {s.iced.unstretched_length:>12.4f}  "
            f"{s.bare.unstretched_length:>12.4f}  (elastic catenary)"]


def _state(s: LumpedSystem, i: int) -> str:
    return "bare" if i == s.shed_index else "iced"


def _percent(fraction: float) -> str:
    return "n/a" if fraction != fraction else f"{100.0 * fraction:.2f} %"


def format_frame(f: FrameSystem) -> str:
    """The spacer-damper frame's constants (docs/model.md §15), derived defaults included."""
    from reference.frame_ode import reported_coordinates
    from reference.frame_solve import iced_equilibrium, rest_frequencies_hz

    closed = f.rest_frequencies_hz
    arm = f.arm_length
    q = iced_equilibrium(f)
    iced, _ = reported_coordinates(f, q, np.zeros_like(q), f.iced_cables)
    start, _ = reported_coordinates(f, q, np.zeros_like(q))
    return "\n".join([
        "",
        "spacer-damper frame (spacer.model = frame, docs/model.md §15)",
        f"  frame: mass {f.frame_mass:.4g} kg, polar inertia {f.frame_inertia:.4g} kg m^2; "
        f"arms: length {arm:g} m, mass {f.arm_mass:.4g} kg, inertia {f.arm_inertia:.4g} kg m^2, "
        f"inclination {f.scene['spacer.arm_inclination_deg']:g} deg; hinge radius r_h "
        f"{np.mean(np.linalg.norm(f.hinge_offset, axis=1)):.4f} m",
        "  subconductor masses without a spacer share [kg]: "
        + ", ".join(f"{m:.2f}" for m in f.cables.mass),
        f"  hinge: K_theta {f.hinge_stiffness:.4g} N m/rad (clamp stiffness K_theta/a^2 "
        f"{f.hinge_stiffness / arm**2:.4g} N/m), block angle psi_b "
        f"{np.degrees(f.block_angle):.4g} deg (block travel a psi_b {arm * f.block_angle * 1000:.4g} "
        f"mm), K_stop {f.stop_stiffness:.4g} N m/rad (at the clamp {f.stop_stiffness / arm**2:.4g} "
        f"N/m), c_theta {f.hinge_damping:.4g} N m s/rad",
        f"  one arm with its iced subconductor, frame held: {closed['arm_soft']:.4g} Hz on the "
        f"elastomer, {closed['arm_blocked']:.4g} Hz blocked",
        "  natural frequencies of the whole frame model at the all-iced rest state [Hz]: "
        + ", ".join(f"{x:.4g}" for x in rest_frequencies_hz(f)),
        f"  release: from the all-iced statics with the frame's weight (the iced cables sag "
        f"{1000 * float(np.mean(iced[f.n:][iced[f.n:] > 0])):.2f} mm under it), the bare "
        f"subconductor {f.shed_index + 1} starts at z = +{start[f.n + f.shed_index]:.4f} m "
        "from its own equilibrium",
    ])


def main(args: argparse.Namespace) -> int:
    """Print the lumped system (and the spacer-damper frame's constants, if it is the model)."""
    scene = scene_from_args(args)
    print(format_system(lump(scene)))
    if scene["spacer.model"] == "frame":
        print(format_frame(build_frame(scene)))
    return 0
