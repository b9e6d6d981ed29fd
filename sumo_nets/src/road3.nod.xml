<?xml version="1.0" encoding="UTF-8"?>
<!-- Straight 3-lane highway, 3000 m. The node line is the LEFT road edge (y = 10.5 m):
     lanes spread to its right, so lane centres are at y = 1.75, 5.25, 8.75 m. -->
<nodes>
    <node id="start" x="0" y="10.5"/>
    <node id="end" x="3000" y="10.5"/>
</nodes>
