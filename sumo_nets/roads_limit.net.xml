<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:25:00.706314+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_limit.nod.xml"/>
        <edge-files value="roads_limit.edg.xml"/>
    </input>

    <output>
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

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,7.00,1000.00,7.00" origBoundary="0.00,7.00,1000.00,7.00" projParameter="!"/>

    <edge id="road" from="start" to="end" priority="-1">
        <lane id="road_0" index="0" speed="13.90" length="1000.00" width="3.50" shape="0.00,1.75 1000.00,1.75"/>
        <lane id="road_1" index="1" speed="13.90" length="1000.00" width="3.50" shape="0.00,5.25 1000.00,5.25"/>
    </edge>

    <junction id="end" type="dead_end" x="1000.00" y="7.00" incLanes="road_0 road_1" intLanes="" shape="1000.00,0.00 1000.00,7.00"/>
    <junction id="start" type="dead_end" x="0.00" y="7.00" incLanes="" intLanes="" shape="0.00,7.00 0.00,0.00"/>

</net>
