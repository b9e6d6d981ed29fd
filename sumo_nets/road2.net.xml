<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T21:26:57.893612+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="road2.nod.xml"/>
        <edge-files value="road2.edg.xml"/>
    </input>

    <output>
        <output-file value="../road2.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,7.00,3000.00,7.00" origBoundary="0.00,7.00,3000.00,7.00" projParameter="!"/>

    <edge id="hw" from="start" to="end" priority="-1">
        <lane id="hw_0" index="0" speed="50.00" length="3000.00" width="3.50" shape="0.00,1.75 3000.00,1.75"/>
        <lane id="hw_1" index="1" speed="50.00" length="3000.00" width="3.50" shape="0.00,5.25 3000.00,5.25"/>
    </edge>

    <junction id="end" type="dead_end" x="3000.00" y="7.00" incLanes="hw_0 hw_1" intLanes="" shape="3000.00,-0.00 3000.00,7.00"/>
    <junction id="start" type="dead_end" x="0.00" y="7.00" incLanes="" intLanes="" shape="0.00,7.00 0.00,-0.00"/>

</net>
