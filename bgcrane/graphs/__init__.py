"""The bond graphs of the seed's systems and of the crane, built on :mod:`bgcrane.bondgraph`.

:mod:`.seed` (the seed's figures: pendulum, arm, crane with its IC-field, wire and winch),
:mod:`.moving_base` (them on a moving base, with the base's IC-field), :mod:`.hydraulic` (the
cylinders' oil circuit), :mod:`.crane_loops` (the luffing crane with its cylinders as bodies,
closed by multipliers), :mod:`.summary` (their summaries for the JSON results, and their
diagrams). The bond-graph engine below knows none of them.
"""
