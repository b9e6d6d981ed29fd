<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 3-lane highway of three chained 400 m edges (1200 m) along +x. The node line is
     the LEFT road edge (y = 10.5 m): lanes spread to its right, centres at y = 1.75, 5.25,
     8.75 m. -->
<nodes>
    <node id="n0" x="0" y="10.5"/>
    <node id="n1" x="400" y="10.5"/>
    <node id="n2" x="800" y="10.5"/>
    <node id="n3" x="1200" y="10.5"/>
</nodes>
