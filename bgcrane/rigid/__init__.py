"""Rigid-body dynamics of a kinematic tree, and of trees closed into loops.

:mod:`.newton_euler` (the recursive algorithms, written once on the math hooks),
:mod:`.kernels` (them traced and compiled per model), :mod:`.model` (:class:`Model`, a fixed
base) and :mod:`.floating` (:class:`FloatingModel`, a free-flyer root), :mod:`.root_motion`
(a prescribed moving root frame), :mod:`.closed_form` (the seed's closed forms of the shipped
chains), :mod:`.chain_system` (a chain with damping and motors as an integrable system),
:mod:`.loops` and :mod:`.loop_kernels` (closed kinematic loops), :mod:`.plausibility` (what
an engine cannot see: physically impossible inertias). Imports :mod:`bgcrane.io`,
:mod:`bgcrane.laws` and :mod:`bgcrane.numerics`.
"""
