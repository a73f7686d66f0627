#!/usr/bin/env python3
"""Orekit side of the OD round trip (issue 25): writes the reference files in
tests/fixtures/orekit/ that tests/od_input.rs compares apsis with.

1. The Fermi Appendix A state and covariance (EME2000) converted by Orekit to GCRF and
   written by Orekit's CCSDS OPM writer (KVN and XML): fermi_gcrf.opm, fermi_gcrf.opm.xml.
2. Orekit's own propagation of that OPM state for one day, two-body (mu of EGM96) and
   EGM96 70x70 (ITRF, IERS 2010), final states in GCRF: orekit_gcrf_1day.csv.
3. apsis's EME2000 ephemeris (argument 3: an OEM from `apsis propagate`) converted by
   Orekit to ITRF (IERS 2010 and IERS 1996 conventions, full EOP): orekit_itrf.csv.

Setup: bash /work/shared/peers/orekit/setup_offline.sh BASE (orekit-jpype 13.1.9, Java 17),
then  $BASE/venv/bin/python tests/interop/orekit_od_roundtrip.py $BASE/orekit-data OUTDIR APSIS_OEM
"""
import sys, os, csv

ORE_DATA, OUTDIR, APSIS_OEM = sys.argv[1], sys.argv[2], sys.argv[3]
import orekit_jpype
orekit_jpype.initVM()
from java.io import File
from java.util import ArrayList
from org.orekit.data import DataContext, DirectoryCrawler
dm = DataContext.getDefault().getDataProvidersManager()
dm.clearProviders()
dm.addProvider(DirectoryCrawler(File(ORE_DATA)))
from org.orekit.forces.gravity.potential import GravityFieldFactory, ICGEMFormatReader
GravityFieldFactory.clearPotentialCoefficientsReaders()
GravityFieldFactory.addPotentialCoefficientsReader(ICGEMFormatReader("EGM96.gfc", False))
from org.orekit.frames import FramesFactory
from org.orekit.time import AbsoluteDate, TimeScalesFactory
from org.orekit.utils import IERSConventions, PVCoordinates
from org.orekit.orbits import CartesianOrbit, OrbitType, PositionAngleType
from org.orekit.propagation import SpacecraftState, ToleranceProvider, StateCovariance
from org.orekit.propagation.numerical import NumericalPropagator
from org.hipparchus.ode.nonstiff import DormandPrince853Integrator
from org.hipparchus.geometry.euclidean.threed import Vector3D
from org.hipparchus.linear import MatrixUtils
from org.orekit.forces.gravity import HolmesFeatherstoneAttractionModel

utc = TimeScalesFactory.getUTC()
eme = FramesFactory.getEME2000()
gcrf = FramesFactory.getGCRF()
itrf10 = FramesFactory.getITRF(IERSConventions.IERS_2010, False)
itrf96 = FramesFactory.getITRF(IERSConventions.IERS_1996, False)

t0 = AbsoluteDate(2022, 8, 7, 4, 36, 9.0, utc)
r0 = [-1368.95e3, -6097.89e3, 2910.01e3]
v0 = [7.46047e3, -1.35143e3, 0.685633e3]
MASS = 4356.0
grav70 = GravityFieldFactory.getNormalizedProvider(70, 70)
MU = grav70.getMu()
# Appendix A item 5, km and km/s (lower triangle as in problems/fermi-2022-appendix-a.opm)
LOW = [[1.08099e-05],
       [8.52541e-08, 9.96553e-07],
       [2.34973e-08, 1.16061e-07, 1.42827e-06],
       [8.24577e-13, 6.07633e-13, 2.84978e-13, 2.15295e-10],
       [7.65901e-12, 1.52655e-14, 1.25831e-14, 3.12933e-13, 6.63691e-11],
       [1.75767e-10, 7.96717e-15, 3.57621e-16, 1.17640e-13, 8.06399e-13, 9.21040e-13]]
P = MatrixUtils.createRealMatrix(6, 6)
for i in range(6):
    for j in range(i + 1):
        P.setEntry(i, j, LOW[i][j] * 1e6)  # km^2 -> m^2 (and km^2/s, km^2/s^2 alike)
        P.setEntry(j, i, LOW[i][j] * 1e6)

orbit_eme = CartesianOrbit(PVCoordinates(Vector3D(*r0), Vector3D(*v0)), eme, t0, MU)
pv_g = orbit_eme.getPVCoordinates(gcrf)
orbit_g = CartesianOrbit(pv_g, gcrf, t0, MU)
cov_g = StateCovariance(P, t0, eme, OrbitType.CARTESIAN, PositionAngleType.TRUE) \
    .changeCovarianceFrame(orbit_eme, gcrf).getMatrix()

# --- 1. the OPM, by Orekit's writer -------------------------------------------------
from org.orekit.files.ccsds.ndm import WriterBuilder
from org.orekit.files.ccsds.ndm.odm import OdmHeader, OdmCommonMetadata, StateVector, CartesianCovariance, SpacecraftParameters, UserDefined
from org.orekit.files.ccsds.ndm.odm.opm import Opm, OpmData
from org.orekit.files.ccsds.section import Segment
from org.orekit.files.ccsds.definitions import FrameFacade, TimeSystem, BodyFacade
from org.orekit.files.ccsds.utils.generation import KvnGenerator, XmlGenerator
from org.orekit.files.ccsds.utils import FileFormat
from org.orekit.bodies import CelestialBodyFactory
from java.lang import StringBuilder

header = OdmHeader()
header.setFormatVersion(3.0)
header.setCreationDate(t0)
header.setOriginator("OREKIT")
meta = OdmCommonMetadata()
meta.setObjectName("FERMI")
meta.setObjectID("2008-029A")
meta.setCenter(BodyFacade("EARTH", CelestialBodyFactory.getEarth()))
meta.setReferenceFrame(FrameFacade.map(gcrf))
meta.setTimeSystem(TimeSystem.UTC)
sv = StateVector()
sv.setEpoch(t0)
p, v = pv_g.getPosition(), pv_g.getVelocity()
for i, x in enumerate([p.getX(), p.getY(), p.getZ()]):
    sv.setP(i, x)
for i, x in enumerate([v.getX(), v.getY(), v.getZ()]):
    sv.setV(i, x)
sc = SpacecraftParameters()
sc.setMass(MASS); sc.setSolarRadArea(14.18); sc.setSolarRadCoeff(0.75)
sc.setDragArea(14.18); sc.setDragCoeff(2.1)
cc = CartesianCovariance(lambda: FrameFacade.map(gcrf))
cc.setEpoch(t0)
cc.setReferenceFrame(FrameFacade.map(gcrf))
for i in range(6):
    for j in range(i + 1):
        cc.setCovarianceMatrixEntry(i, j, cov_g.getEntry(i, j))
data = OpmData(sv, None, sc, cc, ArrayList(), None, MASS)
segs = ArrayList(); segs.add(Segment(meta, data))
opm = Opm(header, segs, IERSConventions.IERS_2010, DataContext.getDefault(), MU)
writer = WriterBuilder().buildOpmWriter()
os.makedirs(OUTDIR, exist_ok=True)
for name, fmt in (("fermi_gcrf.opm", FileFormat.KVN), ("fermi_gcrf.opm.xml", FileFormat.XML)):
    out = StringBuilder()
    gen = KvnGenerator(out, 25, name, 60.0, 0) if fmt == FileFormat.KVN else XmlGenerator(out, 2, name, 60.0, True, None)
    writer.writeMessage(gen, opm)
    gen.close()
    with open(os.path.join(OUTDIR, name), "w") as fh:
        fh.write(str(out.toString()))

# --- 2. Orekit's own propagation of the OPM state, one day ---------------------------
def propagate(with_gravity):
    state0 = SpacecraftState(orbit_g).withMass(MASS)
    tol = ToleranceProvider.getDefaultToleranceProvider(1e-6).getTolerances(orbit_g, OrbitType.CARTESIAN)
    integ = DormandPrince853Integrator(1e-6, 300.0, tol[0], tol[1])
    integ.setInitialStepSize(10.0)
    prop = NumericalPropagator(integ)
    prop.setOrbitType(OrbitType.CARTESIAN)
    prop.setMu(MU)
    if with_gravity:
        prop.addForceModel(HolmesFeatherstoneAttractionModel(itrf10, grav70))
    prop.setInitialState(state0)
    return prop.propagate(t0.shiftedBy(86400.0)).getPVCoordinates(gcrf)

with open(os.path.join(OUTDIR, "orekit_gcrf_1day.csv"), "w", newline="") as fh:
    w = csv.writer(fh)
    w.writerow(["model", "epoch_utc", "x_km", "y_km", "z_km", "vx_kms", "vy_kms", "vz_kms"])
    for model, g in (("two_body", False), ("egm96_70", True)):
        pv = propagate(g)
        p, v = pv.getPosition(), pv.getVelocity()
        w.writerow([model, "2022-08-08T04:36:09.000"] + [f"{x/1e3:.9f}" for x in (p.getX(), p.getY(), p.getZ())]
                   + [f"{x/1e3:.12f}" for x in (v.getX(), v.getY(), v.getZ())])

# --- 3. apsis's EME2000 ephemeris in ITRF, by Orekit ---------------------------------
rows = []
in_meta = False
for line in open(APSIS_OEM):
    s = line.strip()
    if s == "META_START": in_meta = True; continue
    if s == "META_STOP": in_meta = False; continue
    if in_meta or not s or "=" in s: continue
    f = s.split()
    if len(f) == 7: rows.append(f)
with open(os.path.join(OUTDIR, "orekit_itrf.csv"), "w", newline="") as fh:
    w = csv.writer(fh)
    w.writerow(["epoch_utc", "eme_x_km", "eme_y_km", "eme_z_km", "eme_vx_kms", "eme_vy_kms", "eme_vz_kms",
                "itrf2010_x_km", "itrf2010_y_km", "itrf2010_z_km", "itrf2010_vx_kms", "itrf2010_vy_kms", "itrf2010_vz_kms",
                "itrf1996_x_km", "itrf1996_y_km", "itrf1996_z_km", "itrf1996_vx_kms", "itrf1996_vy_kms", "itrf1996_vz_kms"])
    for f in rows[::60]:  # hourly (the OEM is at 60 s)
        date = AbsoluteDate(f[0], utc)
        x = [float(a) * 1e3 for a in f[1:]]
        pv = PVCoordinates(Vector3D(x[0], x[1], x[2]), Vector3D(x[3], x[4], x[5]))
        out = list(f)
        for frame in (itrf10, itrf96):
            q = eme.getTransformTo(frame, date).transformPVCoordinates(pv)
            qp, qv = q.getPosition(), q.getVelocity()
            out += [f"{a/1e3:.9f}" for a in (qp.getX(), qp.getY(), qp.getZ())]
            out += [f"{a/1e3:.12f}" for a in (qv.getX(), qv.getY(), qv.getZ())]
        w.writerow(out)
print("wrote", OUTDIR)
