<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:27:48.755510+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_limit.nod.xml"/>
        <edge-files value="roads_limit.edg.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="../roads_limit.net.xml"/>
    </output>

    <processing>
        <offset.disable-normalization value="true"/>
    </processing>

    <report>
        <no-warnings value="true"/>
    </report>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.5000" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,7.0000,1000.0000,7.0000" origBoundary="0.0000,7.0000,1000.0000,7.0000" projParameter="!"/>

    <edge id="road" from="start" to="end" priority="-1">
        <lane id="road_0" index="0" speed="13.9000" length="1000.0000" width="3.5000" shape="0.0000,1.7500 1000.0000,1.7500"/>
        <lane id="road_1" index="1" speed="13.9000" length="1000.0000" width="3.5000" shape="0.0000,5.2500 1000.0000,5.2500"/>
    </edge>

    <junction id="end" type="dead_end" x="1000.0000" y="7.0000" incLanes="road_0 road_1" intLanes="" shape="1000.0000,0.0000 1000.0000,7.0000"/>
    <junction id="start" type="dead_end" x="0.0000" y="7.0000" incLanes="" intLanes="" shape="0.0000,7.0000 0.0000,0.0000"/>

</net>
