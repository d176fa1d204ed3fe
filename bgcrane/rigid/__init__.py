"""Rigid-body dynamics of a kinematic tree, and of trees closed into loops.

:mod:`.newton_euler` and :mod:`.joint_space` (the recursive algorithms, written once on the
math hooks: Newton-Euler; CRBA, the Coriolis matrix and the Lᵀ D L solve), :mod:`.kernels`
(them traced and compiled per model; the generated code in :mod:`.kernel_source`, the batch
rollout in :mod:`.kernel_rollout`), :mod:`.model` (:class:`Model`, a fixed base; its frames
and Jacobians in :mod:`.kinematics`, its moving-base terms in :mod:`.moving_base`) and
:mod:`.floating` (:class:`FloatingModel`, a free-flyer root), :mod:`.root_motion` (a
prescribed moving root frame), :mod:`.closed_form` (the seed's closed forms of the shipped
chains), :mod:`.chain_system` (a chain with damping and motors as an integrable system),
:mod:`.loops` and :mod:`.loop_kernels` (closed kinematic loops), :mod:`.plausibility` and
:mod:`.urdf_links` (what an engine cannot see: physically impossible inertias, and the URDF's
links read for that check). Imports :mod:`bgcrane.io`, :mod:`bgcrane.laws` and
:mod:`bgcrane.numerics`.
"""
