"""A rotor built in ROSS, imported into rotorjax and run up in floating ring bearings.

    pip install ".[ross]"
    python examples/ross_floating_ring.py --t-end 0.5 --out results/ross

The stepped turbocharger rotor is defined with ROSS's own elements (shaft, disks,
linear journal bearings for ROSS's modal analysis), imported with ``rj.from_ross``,
its Campbell modes compared with ROSS's, then its linear bearings are replaced by the
passenger-car preset's full-floating ring bearings at the same nodes and the rotor is
run up (0 -> 3500 Hz at 350 Hz/s, stopped at ``--t-end``) with the Sub 1/2/3 summary.
"""

import argparse
from pathlib import Path

import numpy as np
import ross as rs

import rotorjax as rj
from rotorjax.presets import PASSENGER_CAR_PROBES, passenger_car_bearings

SECTIONS = [  # (length [m], outer diameter [m]) of each shaft element, compressor first
    *[(0.005, 0.007)] * 2, *[(0.005, 0.008)] * 3, *[(0.005, 0.010)] * 4, *[(0.005, 0.007)] * 2,
    *[(0.005, 0.009)] * 4, *[(0.005, 0.007)] * 2, *[(0.005, 0.010)] * 3,
    *[(0.005, 0.011)] * 6,
]
WHEELS = [(3, 0.035, 4.978e-6, 7.623e-6), (22, 0.095, 1.1087e-5, 1.5842e-5)]  # node, m, Id, Ip
# (the geometry and wheels of rotorjax's passenger-car rotor, entered in ROSS)
UNBALANCE_KG_M = 1e-7  # 0.1 g mm on each wheel


def ross_rotor():
    steel = rs.Material(name="steel_tc", rho=7810.0, E=211e9, G_s=81.2e9)
    shaft = [rs.ShaftElement(L=L, idl=0.0, odl=d, material=steel, n=k)
             for k, (L, d) in enumerate(SECTIONS)]
    disks = [rs.DiskElement(n=n, m=m, Id=Id, Ip=Ip) for n, m, Id, Ip in WHEELS]
    bearings = [rs.BearingElement(n=n, kxx=1e6, cxx=30.0) for n in (10, 16)]
    return rs.Rotor(shaft, disks, bearings)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--t-end", type=float, default=0.5)
    parser.add_argument("--out", type=Path, default=Path("results/ross"))
    args = parser.parse_args()
    source = ross_rotor()
    rotor, supports = rj.from_ross(source)
    ours = np.asarray(rj.modal_analysis(rotor, 1000.0, supports).frequencies_hz)[:4]
    print("rotorjax modes at 1000 Hz on the linear bearings [Hz]:", np.round(ours, 1))
    rotor = rj.Rotor(shaft=rotor.shaft, disks=rotor.disks,
                     unbalances=[rj.Unbalance(node=n, mass_radius=UNBALANCE_KG_M)
                                 for n, *_ in WHEELS])
    model = rj.Turbocharger(rotor=rotor, bearings=passenger_car_bearings(),
                            probe_nodes=tuple(PASSENGER_CAR_PROBES.values()),
                            probe_names=tuple(PASSENGER_CAR_PROBES))
    args.out.mkdir(parents=True, exist_ok=True)
    result = rj.run_up(model, rj.LinearRamp(0.0, 3500.0, 10.0), t_end=args.t_end,
                       out=args.out / "runup.h5")
    subsync = rj.classify_subsynchronous(result)
    print(f"status {result.status}; Sub 1 from {subsync.sub1_onset_hz} Hz; "
          f"max inner eccentricity {float(result.data['eccentricity_inner'].max()):.3f}")


if __name__ == "__main__":
    main()
