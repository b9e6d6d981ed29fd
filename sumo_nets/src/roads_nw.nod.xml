<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 3-lane highway far from the origin, heading north-west (135 degrees CCW from
     east), 1131 m. The node line is the LEFT road edge; the 10.5 m wide road spreads to its
     right (south-west). -->
<nodes>
    <node id="se" x="50000" y="30000"/>
    <node id="nw" x="49200" y="30800"/>
</nodes>
