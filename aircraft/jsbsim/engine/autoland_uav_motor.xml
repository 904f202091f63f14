<?xml version="1.0"?>
<!--
  Brushless DC motor of the autoland_uav.

  Motor constants: Beard and McLain, "Small Unmanned Aircraft", 2nd edition,
  Aerosonde motor (mavsim_python parameters/aerosonde_parameters.py):
  KV = 145 rpm/V, winding resistance 0.042 ohm, no-load current 1.5 A,
  12 Li-Po cells at 3.7 V = 44.4 V.  At full throttle with the 20 in
  propeller this gives about 1.6 kW of shaft power and 85 N of static thrust.
-->
<brushless_dc_motor name="autoland_uav_motor">
  <velocityconstant> 145 </velocityconstant>
  <coilresistance> 0.042 </coilresistance>
  <noloadcurrent> 1.5 </noloadcurrent>
  <maxvolts> 44.4 </maxvolts>
</brushless_dc_motor>
