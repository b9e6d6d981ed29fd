<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="up" from="x0" to="x1" numLanes="3" speed="33.33" width="3.5" spreadType="right"/>
    <edge id="down" from="x1" to="x2" numLanes="3" speed="33.33" width="3.5" spreadType="right"/>
    <edge id="exit" from="x1" to="x3" numLanes="1" speed="25" width="3.5" spreadType="center"
          shape="600,1.75 650,1.2 700,-0.5 750,-3.5 800,-8 850,-15 880,-40"/>
</edges>
