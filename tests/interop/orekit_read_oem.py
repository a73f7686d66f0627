"""Read an apsis CCSDS OEM back with Orekit's own parser (issue 7, must-show 4).

Usage: $OK_PY tests/interop/orekit_read_oem.py ORE_DATA results/fermi-2022-appendix-a/ephemeris.oem
(OK_PY and ORE_DATA come from shared/peers/orekit/setup_offline.sh). Prints the segment's
metadata, the number of states, and the first and last state as Orekit sees them; exits
non-zero if Orekit rejects the file.
"""
import sys

import orekit_jpype as orekit

orekit.initVM()
from orekit_jpype.pyhelpers import setup_orekit_data  # noqa: E402

setup_orekit_data(sys.argv[1], from_pip_library=False)

from org.orekit.data import DataSource  # noqa: E402
from org.orekit.files.ccsds.ndm import ParserBuilder  # noqa: E402

parser = ParserBuilder().buildOemParser()
oem = parser.parseMessage(DataSource(sys.argv[2]))
sats = oem.getSatellites()
for key in sats.keySet():
    sat = sats.get(key)
    for seg in sat.getSegments():
        meta = seg.getMetadata()
        coords = seg.getCoordinates()
        first, last = coords.get(0), coords.get(coords.size() - 1)
        print("object", meta.getObjectName(), "frame", meta.getReferenceFrame().asFrame().getName(),
              "time scale", meta.getTimeSystem(), "states", coords.size())
        for label, c in (("first", first), ("last", last)):
            p, v = c.getPosition(), c.getVelocity()
            print(label, c.getDate(), "r_km", [p.getX() / 1e3, p.getY() / 1e3, p.getZ() / 1e3],
                  "v_kms", [v.getX() / 1e3, v.getY() / 1e3, v.getZ() / 1e3])
print("OK: Orekit parsed the OEM without error")
