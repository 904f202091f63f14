<?xml version="1.0"?>
<!--
  20 x ? inch two-blade propeller of the autoland_uav (Aerosonde class).

  Thrust and torque coefficients: Beard and McLain, "Small Unmanned Aircraft",
  2nd edition, propeller model (mavsim_python parameters/aerosonde_parameters.py):
    C_T(J) = -0.1079 J^2 - 0.06044 J + 0.09357
    C_Q(J) = -0.01664 J^2 + 0.004970 J + 0.005230
  with J = V / (n D).  JSBSim wants C_POWER = P / (rho n^3 D^5) = 2 pi C_Q.
  Diameter 20 in (0.508 m): same source.
  Inertia: thin rod, (1/12) m D^2 with an assumed 60 g blade pair plus motor
  rotor, rounded up to 2.0e-3 kg m^2.
-->
<propeller name="autoland_uav_prop_20in">
  <ixx unit="KG*M2"> 2.0e-03 </ixx>
  <diameter unit="M"> 0.508 </diameter>
  <numblades> 2 </numblades>
  <constspeed> 0 </constspeed>

  <table name="C_THRUST" type="internal">
    <tableData>
         0.00   0.09357
         0.05   0.09028
         0.10   0.08645
         0.15   0.08208
         0.20   0.07717
         0.25   0.07172
         0.30   0.06573
         0.35   0.05920
         0.40   0.05213
         0.45   0.04452
         0.50   0.03638
         0.55   0.02769
         0.60   0.01846
         0.65   0.00870
         0.70  -0.00161
         0.75  -0.01245
         0.80  -0.02384
         0.85  -0.03576
         0.90  -0.04823
         0.95  -0.06123
         1.00  -0.07477
    </tableData>
  </table>

  <table name="C_POWER" type="internal">
    <tableData>
         0.00   0.03286
         0.05   0.03416
         0.10   0.03494
         0.15   0.03519
         0.20   0.03492
         0.25   0.03413
         0.30   0.03282
         0.35   0.03098
         0.40   0.02862
         0.45   0.02574
         0.50   0.02234
         0.55   0.01841
         0.60   0.01396
         0.65   0.00899
         0.70   0.00349
         0.75  -0.00253
         0.80  -0.00907
         0.85  -0.01613
         0.90  -0.02372
         0.95  -0.03183
         1.00  -0.04046
    </tableData>
  </table>
</propeller>
