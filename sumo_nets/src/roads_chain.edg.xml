<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="e0" from="n0" to="n1" numLanes="3" speed="33.33" width="3.5" spreadType="right"/>
    <edge id="e1" from="n1" to="n2" numLanes="3" speed="33.33" width="3.5" spreadType="right"/>
    <edge id="e2" from="n2" to="n3" numLanes="3" speed="33.33" width="3.5" spreadType="right"/>
</edges>
