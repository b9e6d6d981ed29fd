<?xml version="1.0" encoding="UTF-8"?>
<!-- 3-lane right-hand curve of radius 250 m (road centre line = middle lane centre) turning
     135 degrees (589 m), between two 200 m straights: in (heading east, ending at the origin),
     arc (centre of the circle at (0, -250)), out (heading 135 degrees clockwise from east). -->
<nodes>
    <node id="a" x="-200" y="0"/>
    <node id="b" x="0" y="0"/>
    <node id="c" x="176.777" y="-426.777"/>
    <node id="d" x="35.355" y="-568.198"/>
</nodes>
