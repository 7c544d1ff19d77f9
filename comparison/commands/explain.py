"""``spacer-xcheck explain``: the lumped system, the table a student checks by hand."""

from __future__ import annotations

import argparse

from comparison.commands.common import add_scene_arguments, scene_from_args
from reference.lumping import LumpedSystem, lump


def register(sub) -> None:
    """Add the command to the CLI."""
    p = sub.add_parser("explain", help="print the lumped system of a scene",
                       description=__doc__.splitlines()[0])
    add_scene_arguments(p)
    p.set_defaults(func=main)


def format_system(s: LumpedSystem) -> str:
    """Human-readable table of every lumped constant (units in brackets)."""
    sc = s.scene
    out = [f"{sc.bundle} bundle ({s.n} subconductors, {s.n_dof} DOF), ice "
           f"{sc['ice.thickness'] * 1000:g} mm, subconductor {s.shed_index + 1} sheds",
           "",
           "cable statics                     iced          bare",
           f"  tension H [N]            {s.iced.tension:>12.1f}  {s.bare.tension:>12.1f}",
           f"  sag f [m]                {s.iced.sag:>12.4f}  {s.bare.sag:>12.4f}",
           f"  mass per length [kg/m]   {s.iced.mass_per_length:>12.4f}  {s.bare.mass_per_length:>12.4f}",
           f"  sag difference Delta f [m] {s.sag_difference:.4f};  fit half range R [m] "
           f"{s.fit_half_range:.4f};  cable law: {s.cable_law}",
           "",
           "  i  state    m [kg]    c_x [N/m]   k_z0 [N/m]   a1 [N/m]   a2 [N/m^2]  a3 [N/m^3]"
           "   d1 [Ns/m]  d2 [kg/m]  X [m]   Z [m]"]
    for i in range(s.n):
        a1, a2, a3 = s.cable_poly[i]
        state = "bare" if i == s.shed_index else "iced"
        out.append(f"  {i + 1}  {state}  {s.mass[i]:>9.2f}  {s.transverse_stiffness[i]:>10.1f}  "
                   f"{s.small_load_stiffness[i]:>10.1f}  {a1:>10.1f}  {a2:>10.1f}  {a3:>10.2f}  "
                   f"{s.structural_damping[i]:>10.1f}  {s.aero_damping[i]:>8.3f}  "
                   f"{s.nominal_x[i]:>5.3f}  {s.nominal_z[i]:>5.3f}")
    out += ["",
            "spacer members (i-j, rest length [m]): " + ", ".join(
                f"{i + 1}-{j + 1} {l:.4f}" for (i, j), l in zip(s.members, s.rest_length)),
            f"  c_s = {s.spacer_stiffness:.4g} N/m, c_s3 = {s.spacer_cubic:.4g} N/m^3, "
            f"c_s0 = {s.spacer_offset:.4g} N, Delta l_0 = {s.critical_elongation:g} m, "
            f"d_s = {s.spacer_damping:.1f} N s/m",
            f"initial state: z_{s.shed_index + 1} = +{s.sag_difference:.4f} m "
            "(the bare cable released from the iced position), all else zero"]
    return "\n".join(out)


def main(args: argparse.Namespace) -> int:
    """Print the lumped system."""
    print(format_system(lump(scene_from_args(args))))
    return 0
