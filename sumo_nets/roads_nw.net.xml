<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:27:49.378019+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_nw.nod.xml"/>
        <edge-files value="roads_nw.edg.xml"/>
    </input>

    <output>
        <precision value="4"/>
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

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.5000" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.0000,0.0000" convBoundary="49200.0000,30000.0000,50000.0000,30800.0000" origBoundary="49200.0000,30000.0000,50000.0000,30800.0000" projParameter="!"/>

    <edge id="nw" from="se" to="nw" priority="-1">
        <lane id="nw_0" index="0" speed="33.3300" length="1131.3708" width="3.7500" shape="50006.0988,30006.0988 49206.0988,30806.0988"/>
        <lane id="nw_1" index="1" speed="33.3300" length="1131.3708" width="3.5000" shape="50003.5355,30003.5355 49203.5355,30803.5355"/>
        <lane id="nw_2" index="2" speed="33.3300" length="1131.3708" width="3.2500" shape="50001.1490,30001.1490 49201.1490,30801.1490"/>
    </edge>

    <junction id="nw" type="dead_end" x="49200.0000" y="30800.0000" incLanes="nw_0 nw_1 nw_2" intLanes="" shape="49207.4246,30807.4246 49200.0000,30800.0000"/>
    <junction id="se" type="dead_end" x="50000.0000" y="30000.0000" incLanes="" intLanes="" shape="50000.0000,30000.0000 50007.4246,30007.4246"/>

</net>
