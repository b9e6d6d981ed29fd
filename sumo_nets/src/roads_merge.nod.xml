<?xml version="1.0" encoding="UTF-8"?>
<!-- On-ramp merge along +x, lanes 3.2 m wide. Mainline: up (3 lanes, 500 m), acc (4 lanes,
     250 m: the on-ramp's acceleration lane added on the right), down (3 lanes, 500 m). The
     mainline's node line is its LEFT road edge (y = 9.6 m), so through lane centres are at
     y = 1.6, 4.8, 8.0 m and the acceleration lane's at y = -1.6 m. The 1-lane on-ramp starts
     50 m right of the road and joins the acceleration lane, tangentially, at x = 500 m. -->
<nodes>
    <node id="m0" x="0" y="9.6"/>
    <node id="m1" x="500" y="9.6"/>
    <node id="m2" x="750" y="9.6"/>
    <node id="m3" x="1250" y="9.6"/>
    <node id="r0" x="200" y="-51.6"/>
</nodes>
