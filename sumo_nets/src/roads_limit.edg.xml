<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="road" from="start" to="end" numLanes="2" speed="13.9" width="3.5" spreadType="right"/>
</edges>
