"""The knuckle-boom crane: :mod:`.cylinders` (the luff and knuckle cylinders as modulated
transformers), :mod:`.cylinder_bodies` (the cylinders as barrel and rod bodies, the MJCF),
:mod:`.winch` (drum and drive), :mod:`.system` (crane, wire, payload, cylinders and motors as
one integrable system, on a fixed or moving base) and :mod:`.rollout` (its compiled rollouts,
and the seed's chains'). Imports the sea, the rigid-body core, the laws and I/O below it.
"""
