<?xml version="1.0" encoding="UTF-8"?>
<!-- Off-ramp along +x, lanes 3.5 m wide: up (3 lanes, 600 m), then the mainline goes on as
     down (3 lanes, 500 m) and a 1-lane off-ramp leaves from the right-hand lane, bending away
     to the right over 300 m. The mainline's node line is its left road edge (y = 10.5 m). -->
<nodes>
    <node id="x0" x="0" y="10.5"/>
    <node id="x1" x="600" y="10.5"/>
    <node id="x2" x="1100" y="10.5"/>
    <node id="x3" x="880" y="-40"/>
</nodes>
