<?xml version="1.0" encoding="UTF-8"?>
<!-- Through lanes 0, 1, 2 continue as lanes 1, 2, 3 of the acceleration edge and back as 0, 1,
     2 after it; the ramp feeds the acceleration lane (acc_0), which ends with the edge. -->
<connections>
    <connection from="up" to="acc" fromLane="0" toLane="1"/>
    <connection from="up" to="acc" fromLane="1" toLane="2"/>
    <connection from="up" to="acc" fromLane="2" toLane="3"/>
    <connection from="ramp" to="acc" fromLane="0" toLane="0"/>
    <connection from="acc" to="down" fromLane="1" toLane="0"/>
    <connection from="acc" to="down" fromLane="2" toLane="1"/>
    <connection from="acc" to="down" fromLane="3" toLane="2"/>
</connections>
