<?xml version="1.0" encoding="UTF-8"?>
<!-- Lane widths 3.75 / 3.5 / 3.25 m, rightmost (index 0) first. -->
<edges>
    <edge id="nw" from="se" to="nw" numLanes="3" speed="33.33" spreadType="right">
        <lane index="0" width="3.75"/>
        <lane index="1" width="3.5"/>
        <lane index="2" width="3.25"/>
    </edge>
</edges>
