"""The one kernel set: every piece of the controller's and the plant's maths, compiled once
(numba) and called by the Python controller, the Python simulator loop and the compiled
flight loop alike (``docs/architecture.md``).

- :mod:`.layout`: every array layout and code (parameters, memory, obstacle table, log row,
  row kinds, statuses, fallbacks), declared once;
- :mod:`.motion`: obstacle motion laws and the reference law;
- :mod:`.ellipse`, :mod:`.barriers`: the barrier rows of every shape and the walls, their
  values, the true-geometry clearance;
- :mod:`.position`, :mod:`.attitude`: the two QP layers, assembly and fallbacks, and the
  mapping;
- :mod:`.step`: one control step, as a state machine around its QP solves;
- :mod:`.output`: what a step hands back to Python, in one array;
- :mod:`.plant`: dynamics, rotor limits, RK4;
- :mod:`.flight`: the log row, the stop conditions, the whole compiled flight.

Kernels that allocate nothing run without numba's reference counting; the few that
allocate keep it (:mod:`.options`).
"""
