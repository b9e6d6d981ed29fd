<?xml version="1.0" encoding="UTF-8"?>
<!-- 3-lane left-hand curve of radius 1000 m (road centre line = middle lane centre), 1.2 rad
     (68.75 degrees, 1200 m), starting at the origin heading east; centre of the circle at
     (0, 1000). -->
<nodes>
    <node id="start" x="0.000" y="0.000"/>
    <node id="end" x="932.039" y="637.642"/>
</nodes>
