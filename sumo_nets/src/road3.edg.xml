<?xml version="1.0" encoding="UTF-8"?>
<edges>
    <edge id="hw" from="start" to="end" numLanes="3" speed="50" width="3.5" spreadType="right"/>
</edges>
