"""The spacer model as an Exudyn multibody system (2-D mass points and connectors).

* :mod:`multibody.build`: ``build(system)`` sets the model up (read it as a tutorial);
* :mod:`multibody.solve`: ``solve(system, method)`` integrates it with any Exudyn dynamic
  solver and returns a :class:`reference.result.Trajectory`;
* :mod:`multibody.statics`: ``static_equilibrium`` and ``eigenvalues`` with Exudyn's static
  solver and linearisation.

Only ``reference.scene``, ``reference.cable``, ``reference.lumping`` and ``reference.result``
are imported from the reference side: the forces are assembled here, independently.
Nothing is re-exported here on purpose: a function ``multibody.solve`` would shadow the
module ``multibody.solve`` (``import multibody.solve as m`` would then give the function).
Import from the modules: ``from multibody.solve import solve``.
"""
