"""Convert MSS's supply-vessel RAO table (supply.mat) into bgcrane's RAO CSV, once.

Usage: ``python tools/convert_mss_rao.py PATH/TO/supply.mat [OUT.csv]`` (default
``models/vessels/mss_supply_rao.csv``). Reads ``vessel.motionRAO`` (amp, phase per dof, 36
frequencies x 36 headings x speeds; zero speed is taken) and ``vessel.headings`` [rad], as
MSS's ``waveMotionRAO.m`` does, and writes one row per dof, heading and frequency: amplitude
in m/m (surge, sway, heave) and rad/m (roll, pitch, yaw), phase in rad. The source is the
Marine Systems Simulator by Thor I. Fossen (MIT licence, models/vessels/LICENSE-MSS).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import scipy.io

DOFS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
HEADER = """# Motion RAOs of the MSS offshore supply vessel at zero speed (Lpp 82.8 m, B 19.2 m,
# T 6 m), converted by tools/convert_mss_rao.py from HYDRO/vessels_shipx/supply/supply.mat of the
# Marine Systems Simulator (Thor I. Fossen, MIT licence: models/vessels/LICENSE-MSS),
# computed there with ShipX/VERES. Headings: 0 following sea, 180 head sea (MSS).
# amplitude: m per m of wave amplitude (surge, sway, heave), rad per m (roll, pitch, yaw).
"""


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    src = Path(argv[0])
    out = (
        Path(argv[1])
        if len(argv) > 1
        else Path(__file__).resolve().parents[1] / ("models/vessels/mss_supply_rao.csv")
    )
    vessel = scipy.io.loadmat(src, squeeze_me=True, struct_as_record=False)["vessel"]
    rao = vessel.motionRAO
    omega = np.asarray(rao.w, float)
    headings = np.degrees(np.asarray(vessel.headings, float))
    lines = [HEADER.rstrip("\n"), "dof,heading_deg,omega_rad_s,amplitude,phase_rad"]
    for d, dof in enumerate(DOFS):
        amp = np.asarray(rao.amp[d], float)[:, :, 0]  # (frequency, heading), zero speed
        phase = np.asarray(rao.phase[d], float)[:, :, 0]
        for j, h in enumerate(headings):
            for k, w in enumerate(omega):
                vals = (float(h), float(w), float(amp[k, j]), float(phase[k, j]))
                lines.append(dof + "".join(f",{x:.10g}" for x in vals))
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}: {len(lines) - 2} rows")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
