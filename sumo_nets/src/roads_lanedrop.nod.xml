<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane drop along +x, lanes 3.5 m wide, right road edge at y = 0 throughout: e0 (3 lanes,
     500 m) then e1 (2 lanes, 500 m); the leftmost lane ends at x = 500 m. e0's node line is its
     left road edge (y = 10.5 m); e1's shape is its own left edge (y = 7 m). -->
<nodes>
    <node id="n0" x="0" y="10.5"/>
    <node id="n1" x="500" y="10.5"/>
    <node id="n2" x="1000" y="7"/>
</nodes>
