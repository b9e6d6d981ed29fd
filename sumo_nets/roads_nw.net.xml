<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:25:10.983086+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_nw.nod.xml"/>
        <edge-files value="roads_nw.edg.xml"/>
    </input>

    <output>
        <output-file value="../roads_nw.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="49200.00,30000.00,50000.00,30800.00" origBoundary="49200.00,30000.00,50000.00,30800.00" projParameter="!"/>

    <edge id="nw" from="se" to="nw" priority="-1">
        <lane id="nw_0" index="0" speed="33.33" length="1131.37" width="3.75" shape="50006.10,30006.10 49206.10,30806.10"/>
        <lane id="nw_1" index="1" speed="33.33" length="1131.37" width="3.50" shape="50003.54,30003.54 49203.54,30803.54"/>
        <lane id="nw_2" index="2" speed="33.33" length="1131.37" width="3.25" shape="50001.15,30001.15 49201.15,30801.15"/>
    </edge>

    <junction id="nw" type="dead_end" x="49200.00" y="30800.00" incLanes="nw_0 nw_1 nw_2" intLanes="" shape="49207.42,30807.42 49200.00,30800.00"/>
    <junction id="se" type="dead_end" x="50000.00" y="30000.00" incLanes="" intLanes="" shape="50000.00,30000.00 50007.42,30007.42"/>

</net>
