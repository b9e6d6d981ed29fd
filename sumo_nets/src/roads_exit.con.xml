<?xml version="1.0" encoding="UTF-8"?>
<!-- All three lanes go on; the right-hand lane also leads onto the off-ramp. -->
<connections>
    <connection from="up" to="down" fromLane="0" toLane="0"/>
    <connection from="up" to="down" fromLane="1" toLane="1"/>
    <connection from="up" to="down" fromLane="2" toLane="2"/>
    <connection from="up" to="exit" fromLane="0" toLane="0"/>
</connections>
