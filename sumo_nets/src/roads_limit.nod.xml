<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 2-lane road, 1000 m along +x, speed limit 13.9 m/s (50 km/h). The node line is
     the LEFT road edge (y = 7 m): lane centres at y = 1.75, 5.25 m. -->
<nodes>
    <node id="start" x="0" y="7"/>
    <node id="end" x="1000" y="7"/>
</nodes>
