<?xml version="1.0" encoding="UTF-8"?>
<!-- Lanes 0 and 1 continue; lane 2 (the leftmost) ends at the node. -->
<connections>
    <connection from="e0" to="e1" fromLane="0" toLane="0"/>
    <connection from="e0" to="e1" fromLane="1" toLane="1"/>
</connections>
