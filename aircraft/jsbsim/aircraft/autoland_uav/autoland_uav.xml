<?xml version="1.0"?>
<!--
  autoland_uav: a fixed-wing UAV of the Aerosonde class (2.9 m span, 11 kg,
  approach at 17 m/s) written for marker-autoland.

  Sources (facts and figures only; the model is this project's own):
  [BM]  R. W. Beard and T. W. McLain, "Small Unmanned Aircraft: Theory and
        Practice", Princeton University Press, 2nd-edition Aerosonde parameters
        as published with the book's simulator (mavsim_python,
        parameters/aerosonde_parameters.py).  Mass, inertia, geometry, all
        stability and control derivatives, the lift blend, the propeller and
        the motor.
  [RAY] D. P. Raymer, "Aircraft Design: A Conceptual Approach", 5th ed.:
        plain-flap lift increment (eq. 12.21), flap drag (eq. 12.61), fixed
        landing-gear drag (table 12.6).
  [MCC] B. W. McCormick, "Aerodynamics, Aeronautics and Flight Mechanics",
        1979: ground-effect factor on induced drag,
        phi = (16 h/b)^2 / (1 + (16 h/b)^2).
  [SEL] M. S. Selig et al., "Summary of Low-Speed Airfoil Data", vol. 1, 1995:
        CLmax of low-Reynolds-number wing sections (sets the stall angle).
  [C172] JSBSim's shipped c172p ground reactions: tyre friction coefficients
        (static 0.8, dynamic 0.5, rolling 0.02).

  Departures from the real Aerosonde, which was a pusher launched from a car
  roof and belly-landed: a tractor propeller, a tricycle gear with nose-wheel
  steering and main-wheel brakes, and 60 %-span plain flaps, so that the
  aircraft can land on a runway.  The tables of CL(alpha), the stall drag
  and the flap increment are computed by aircraft/tools/aero_tables.py.

  Structural frame: x aft from the propeller hub, y right, z up, metres.
  Signs (as JSBSim and [BM]): + elevator = trailing edge down (nose down),
  + aileron = roll right, + rudder = trailing edge left (nose left).
-->
<fdm_config name="autoland_uav" version="2.0" release="BETA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

  <fileheader>
    <author> marker-autoland developers </author>
    <filecreationdate> 2026-12-12 </filecreationdate>
    <version> 1.0 </version>
    <description> Aerosonde-class fixed-wing UAV with tricycle gear, flaps and an electric motor </description>
    <reference refID="BM" author="R. W. Beard, T. W. McLain" title="Small Unmanned Aircraft: Theory and Practice" date="2012"/>
    <reference refID="RAY" author="D. P. Raymer" title="Aircraft Design: A Conceptual Approach" date="2012"/>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.55 </wingarea>          <!-- [BM] S -->
    <wingspan unit="M"> 2.8956 </wingspan>         <!-- [BM] b -->
    <chord unit="M"> 0.18994 </chord>              <!-- [BM] c -->
    <htailarea unit="M2"> 0.10 </htailarea>        <!-- geometry only (not used by the aero model) -->
    <htailarm unit="M"> 1.00 </htailarm>
    <vtailarea unit="M2"> 0.05 </vtailarea>
    <vtailarm unit="M"> 1.00 </vtailarm>
    <!-- [BM] derivatives are about the CG: the aerodynamic reference point is the CG. -->
    <location name="AERORP" unit="M"> <x> 0.45 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> 0.15 </x> <y> 0 </y> <z> -0.05 </z> </location>
    <location name="VRP" unit="M"> <x> 0.45 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.824 </ixx>                <!-- [BM] Jx -->
    <iyy unit="KG*M2"> 1.135 </iyy>                <!-- [BM] Jy -->
    <izz unit="KG*M2"> 1.759 </izz>                <!-- [BM] Jz -->
    <ixz unit="KG*M2"> 0.120 </ixz>                <!-- [BM] Jxz -->
    <emptywt unit="KG"> 11.0 </emptywt>            <!-- [BM] mass, battery and gear included -->
    <location name="CG" unit="M"> <x> 0.45 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <!-- Tricycle gear.  Static loads: nose 30 %, each main 35 % of 107.9 N.  The mains stand 0.15 m behind the CG, 0.40 m below it: braking up to a friction of 0.15/0.40 = 0.37 cannot tip the aircraft onto its nose.
         Spring: 3000 N/m per main (1.4 cm static compression; 10 cm stroke
         absorbs a 2.1 m/s sink on two mains).  Damping about 0.6 of critical
         for the 4.2 kg each main carries: 2 * 0.6 * sqrt(3000 * 4.2) = 135 N s/m. -->
    <contact type="BOGEY" name="NOSE">
      <location unit="M"> <x> 0.10 </x> <y> 0 </y> <z> -0.40 </z> </location>
      <static_friction> 0.8 </static_friction>      <!-- [C172] -->
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="N/M"> 2000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 90 </damping_coeff>
      <max_steer unit="DEG"> 25 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.60 </x> <y> -0.35 </y> <z> -0.40 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 135 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> LEFT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.60 </x> <y> 0.35 </y> <z> -0.40 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.02 </rolling_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 135 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> RIGHT </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <!-- Structure: any of these touching the ground is a crash. -->
    <contact type="STRUCTURE" name="LEFT_WINGTIP">
      <location unit="M"> <x> 0.45 </x> <y> -1.4478 </y> <z> 0 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 1000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_WINGTIP">
      <location unit="M"> <x> 0.45 </x> <y> 1.4478 </y> <z> 0 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 1000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="TAIL">
      <location unit="M"> <x> 1.60 </x> <y> 0 </y> <z> -0.05 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 1000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="PROPELLER_TIP">
      <location unit="M"> <x> 0.0 </x> <y> 0 </y> <z> -0.254 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 1000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="BELLY">
      <location unit="M"> <x> 0.45 </x> <y> 0 </y> <z> -0.10 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 1000 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <engine file="autoland_uav_motor">
      <feed> 0 </feed>
      <thruster file="autoland_uav_prop_20in">
        <sense> 1 </sense>
        <location unit="M"> <x> 0.0 </x> <y> 0 </y> <z> 0 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
      </thruster>
    </engine>
    <!-- The battery is modelled as a tank that never empties (the motor draws no fuel). -->
    <tank type="FUEL">
      <location unit="M"> <x> 0.45 </x> <y> 0 </y> <z> 0 </z> </location>
      <capacity unit="KG"> 0.001 </capacity>
      <contents unit="KG"> 0 </contents>
    </tank>
  </propulsion>

  <flight_control name="autoland_uav">
    <!-- Trim (set by JSBSim's trim at reset) adds to the command, as on the c172p.
         Servos: 300 deg/s rate limit (5.24 rad/s), typical of metal-gear UAV servos. -->
    <channel name="Pitch">
      <summer name="fcs/elevator-sum-norm">
        <input> fcs/elevator-cmd-norm </input>
        <input> fcs/pitch-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/elevator-scaled-rad">
        <input> fcs/elevator-sum-norm </input>
        <range> <min> -0.5236 </min> <max> 0.5236 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/elevator-actuator">
        <input> fcs/elevator-scaled-rad </input>
        <rate_limit> 5.24 </rate_limit>
        <output> fcs/elevator-pos-rad </output>
      </actuator>
    </channel>
    <channel name="Roll">
      <summer name="fcs/aileron-sum-norm">
        <input> fcs/aileron-cmd-norm </input>
        <input> fcs/roll-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/aileron-scaled-rad">
        <input> fcs/aileron-sum-norm </input>
        <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/aileron-actuator">
        <input> fcs/aileron-scaled-rad </input>
        <rate_limit> 5.24 </rate_limit>
        <output> fcs/aileron-pos-rad </output>
      </actuator>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/rudder-sum-norm">
        <input> fcs/rudder-cmd-norm </input>
        <input> fcs/yaw-trim-cmd-norm </input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/rudder-scaled-rad">
        <input> fcs/rudder-sum-norm </input>
        <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/rudder-actuator">
        <input> fcs/rudder-scaled-rad </input>
        <rate_limit> 5.24 </rate_limit>
        <output> fcs/rudder-pos-rad </output>
      </actuator>
    </channel>
    <channel name="Flaps">
      <!-- Full flap (30 deg) in 2 s. -->
      <kinematic name="fcs/flap-control">
        <input> fcs/flap-cmd-norm </input>
        <traverse>
          <setting> <position> 0 </position> <time> 0 </time> </setting>
          <setting> <position> 30 </position> <time> 2 </time> </setting>
        </traverse>
        <output> fcs/flap-pos-deg </output>
      </kinematic>
      <fcs_function name="fcs/flap-pos-norm">
        <function> <quotient> <property> fcs/flap-pos-deg </property> <value> 30 </value> </quotient> </function>
      </fcs_function>
    </channel>
  </flight_control>

  <aerodynamics>
    <!-- Lift, pitching moment, induced and stall drag scale with the dynamic pressure of the flow
         in the plane of symmetry (aero/qbarUW-psf = qbar cos^2 beta): the [BM] coefficients hold
         for small sideslip, and with the total qbar a strong crosswind at low groundspeed would
         push the aircraft along with a lift force tilted by an ill-defined alpha. -->
    <!-- Induced-drag factor 1 / (pi e AR), e = 0.9 [BM], AR = b^2 / S = 15.245. -->
    <function name="aero/induced-drag-factor">
      <description> 1/(pi e AR) times the ground-effect factor [MCC] </description>
      <product>
        <value> 0.023202 </value>
        <table>
          <independentVar lookup="row"> aero/h_b-mac-ft </independentVar>
          <!-- h/b  phi = (16 h/b)^2 / (1 + (16 h/b)^2) -->
          <tableData>
            0.00  0.000
            0.05  0.390
            0.10  0.719
            0.15  0.852
            0.20  0.911
            0.30  0.958
            0.50  0.985
            1.00  0.996
            2.00  1.000
          </tableData>
        </table>
      </product>
    </function>

    <axis name="DRAG">
      <function name="aero/force/drag_parasite">
        <description> Parasite drag, CD0 = 0.043 [BM], plus fixed gear 0.010 (estimated from [RAY] table 12.6 for three 80 mm wheels on faired struts) </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <value> 0.053 </value> </product>
      </function>
      <function name="aero/force/drag_induced">
        <description> Induced drag CL^2/(pi e AR) [BM eq. 4.11], reduced in ground effect [MCC] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property>
          <property> aero/cl-squared </property> <property> aero/induced-drag-factor </property> </product>
      </function>
      <function name="aero/force/drag_stall">
        <description> Separated-flow drag, flat plate 2 sin^2(alpha) blended in by [BM] sigma (aero_tables.py) </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
              -1.5708   2.0000
              -0.5236   0.5000
              -0.3491   0.2323
              -0.2793   0.1234
              -0.2443   0.0503
              -0.2094   0.0101
              -0.1745   0.0014
              -0.1047   0.0000
               0.1047   0.0000
               0.1396   0.0002
               0.1571   0.0005
               0.1745   0.0014
               0.1920   0.0038
               0.2094   0.0101
               0.2269   0.0242
               0.2443   0.0503
               0.2618   0.0862
               0.2793   0.1234
               0.3142   0.1836
               0.3491   0.2323
               0.4363   0.3572
               0.5236   0.5000
               0.7854   1.0000
               1.0472   1.5000
               1.5708   2.0000
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/drag_elevator">
        <description> Elevator drag, CD_de = 0.0135 per rad of |deflection| [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <abs> <property> fcs/elevator-pos-rad </property> </abs> <value> 0.0135 </value> </product>
      </function>
      <function name="aero/force/drag_flap">
        <description> Plain-flap drag [RAY eq. 12.61]: 0.0144 (cf/c = 0.25) (Sflap/S = 0.6) (delta_f - 10 deg), 0 below 10 deg </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <table>
            <independentVar lookup="row"> fcs/flap-pos-deg </independentVar>
            <tableData>
               0   0.0000
              10   0.0000
              20   0.0216
              30   0.0432
            </tableData>
          </table>
        </product>
      </function>
    </axis>

    <axis name="SIDE">
      <function name="aero/force/side_beta">
        <description> CY_beta = -0.98 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> aero/beta-rad </property> <value> -0.98 </value> </product>
      </function>
      <function name="aero/force/side_aileron">
        <description> CY_da = 0.075 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/aileron-pos-rad </property> <value> 0.075 </value> </product>
      </function>
      <function name="aero/force/side_rudder">
        <description> CY_dr = 0.19 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/rudder-pos-rad </property> <value> 0.19 </value> </product>
      </function>
    </axis>

    <axis name="LIFT">
      <function name="aero/force/lift_alpha">
        <description> CL(alpha): CL0 = 0.23, CL_alpha = 5.61 [BM], blended to a flat plate by [BM] eq. 4.10, M = 50, alpha0 = 0.25 rad [SEL] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
              -1.5708  -0.0000
              -0.5236  -0.4330
              -0.3491  -0.2304
              -0.2793  -0.3700
              -0.2443  -0.6993
              -0.2094  -0.8449
              -0.1745  -0.7336
              -0.1047  -0.3572
              -0.0349   0.0342
               0.0000   0.2300
               0.0349   0.4258
               0.0698   0.6216
               0.1047   0.8169
               0.1396   1.0094
               0.1571   1.1011
               0.1745   1.1833
               0.1920   1.2426
               0.2094   1.2514
               0.2269   1.1665
               0.2443   0.9616
               0.2618   0.6891
               0.2793   0.4565
               0.3142   0.2520
               0.3491   0.2336
               0.4363   0.3240
               0.5236   0.4330
               0.7854   0.7071
               1.0472   0.7500
               1.5708   0.0000
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift_flap">
        <description> Plain-flap lift increment 0.5 at full flap [RAY eq. 12.21], fading out in separated flow </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/flap-pos-norm </property>
          <table>
            <independentVar lookup="row"> aero/alpha-rad </independentVar>
            <tableData>
              -0.3491   0.0035
              -0.2793   0.0940
              -0.2443   0.2851
              -0.2094   0.4419
              -0.1745   0.4888
              -0.1047   0.4997
               0.1047   0.4997
               0.1396   0.4980
               0.1571   0.4952
               0.1745   0.4888
               0.1920   0.4739
               0.2094   0.4419
               0.2269   0.3802
               0.2443   0.2851
               0.2618   0.1783
               0.2793   0.0940
               0.3142   0.0194
               0.3491   0.0035
               0.4363   0.0000
            </tableData>
          </table>
        </product>
      </function>
      <function name="aero/force/lift_pitch_rate">
        <description> CL_q = 7.95 [BM] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property>
          <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> <value> 7.95 </value> </product>
      </function>
      <function name="aero/force/lift_elevator">
        <description> CL_de = 0.13 [BM] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property>
          <property> fcs/elevator-pos-rad </property> <value> 0.13 </value> </product>
      </function>
    </axis>

    <axis name="ROLL">
      <function name="aero/moment/roll_beta">
        <description> Cl_beta = -0.13 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property> <value> -0.13 </value> </product>
      </function>
      <function name="aero/moment/roll_damping">
        <description> Cl_p = -0.51 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> <value> -0.51 </value> </product>
      </function>
      <function name="aero/moment/roll_yaw_rate">
        <description> Cl_r = 0.25 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> <value> 0.25 </value> </product>
      </function>
      <function name="aero/moment/roll_aileron">
        <description> Cl_da = 0.17 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> fcs/aileron-pos-rad </property> <value> 0.17 </value> </product>
      </function>
      <function name="aero/moment/roll_rudder">
        <description> Cl_dr = 0.0024 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property> <value> 0.0024 </value> </product>
      </function>
    </axis>

    <axis name="PITCH">
      <function name="aero/moment/pitch_zero">
        <description> Cm0 = 0.0135 [BM] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/cbarw-ft </property>
          <value> 0.0135 </value> </product>
      </function>
      <function name="aero/moment/pitch_alpha">
        <description> Cm_alpha = -2.74 [BM] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/cbarw-ft </property>
          <property> aero/alpha-rad </property> <value> -2.74 </value> </product>
      </function>
      <function name="aero/moment/pitch_damping">
        <description> Cm_q = -38.21 [BM] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/cbarw-ft </property>
          <property> aero/ci2vel </property> <property> velocities/q-aero-rad_sec </property> <value> -38.21 </value> </product>
      </function>
      <function name="aero/moment/pitch_elevator">
        <description> Cm_de = -0.99 [BM] </description>
        <product> <property> aero/qbarUW-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/cbarw-ft </property>
          <property> fcs/elevator-pos-rad </property> <value> -0.99 </value> </product>
      </function>
    </axis>

    <axis name="YAW">
      <function name="aero/moment/yaw_beta">
        <description> Cn_beta = 0.073 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property> <value> 0.073 </value> </product>
      </function>
      <function name="aero/moment/yaw_roll_rate">
        <description> Cn_p = -0.069 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/p-aero-rad_sec </property> <value> -0.069 </value> </product>
      </function>
      <function name="aero/moment/yaw_damping">
        <description> Cn_r = -0.095 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property> <property> velocities/r-aero-rad_sec </property> <value> -0.095 </value> </product>
      </function>
      <function name="aero/moment/yaw_aileron">
        <description> Cn_da = -0.011 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> fcs/aileron-pos-rad </property> <value> -0.011 </value> </product>
      </function>
      <function name="aero/moment/yaw_rudder">
        <description> Cn_dr = -0.069 [BM] </description>
        <product> <property> aero/qbar-psf </property> <property> metrics/Sw-sqft </property> <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property> <value> -0.069 </value> </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
