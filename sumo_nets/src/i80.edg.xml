<?xml version="1.0" encoding="UTF-8"?>
<!-- Mainline: one straight 6-lane edge (SUMO lane index 0 = NGSIM lane 6 ... index 5 = lane 1,
     HOV; the HOV restriction is not modelled). 65 mph = 29.06 m/s.
     On-ramp (NGSIM lane 7): its own 1-lane edge alongside lane 6, ending where the merge
     area ends. It is not joined to the mainline by a junction: the coupling's road frame is
     built from one straight edge, and a junction would cut the mainline in two. Recorded
     vehicles move between the two freely (moveToXY with keepRoute=2). -->
<edges>
    <edge id="i80" from="main_in" to="main_out" numLanes="6" speed="29.06" width="3.6576"
          spreadType="right"/>
    <edge id="i80_ramp" from="ramp_in" to="ramp_end" numLanes="1" speed="29.06" width="3.6576"
          spreadType="right"/>
</edges>
