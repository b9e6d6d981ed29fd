<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-17T07:25:00.813278+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="roads_lanedrop.nod.xml"/>
        <edge-files value="roads_lanedrop.edg.xml"/>
        <connection-files value="roads_lanedrop.con.xml"/>
    </input>

    <output>
        <output-file value="../roads_lanedrop.net.xml"/>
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

    <location netOffset="0.00,0.00" convBoundary="0.00,7.00,1000.00,10.50" origBoundary="0.00,7.00,1000.00,10.50" projParameter="!"/>

    <edge id=":n1_0" function="internal">
        <lane id=":n1_0_0" index="0" speed="33.33" length="8.00" width="3.50" shape="496.00,1.75 504.00,1.75"/>
        <lane id=":n1_0_1" index="1" speed="33.33" length="8.00" width="3.50" shape="496.00,5.25 504.00,5.25"/>
    </edge>

    <edge id="e0" from="n0" to="n1" priority="-1">
        <lane id="e0_0" index="0" speed="33.33" length="496.00" width="3.50" shape="0.00,1.75 496.00,1.75"/>
        <lane id="e0_1" index="1" speed="33.33" length="496.00" width="3.50" shape="0.00,5.25 496.00,5.25"/>
        <lane id="e0_2" index="2" speed="33.33" length="496.00" width="3.50" shape="0.00,8.75 496.00,8.75"/>
    </edge>
    <edge id="e1" from="n1" to="n2" priority="-1" shape="500.00,7.00 1000.00,7.00">
        <lane id="e1_0" index="0" speed="33.33" length="496.00" width="3.50" shape="504.00,1.75 1000.00,1.75"/>
        <lane id="e1_1" index="1" speed="33.33" length="496.00" width="3.50" shape="504.00,5.25 1000.00,5.25"/>
    </edge>

    <junction id="n0" type="dead_end" x="0.00" y="10.50" incLanes="" intLanes="" shape="0.00,10.50 0.00,0.00"/>
    <junction id="n1" type="priority" x="500.00" y="10.50" incLanes="e0_0 e0_1 e0_2" intLanes=":n1_0_0 :n1_0_1" shape="504.00,7.00 504.00,0.00 496.00,0.00 496.00,10.50 499.04,9.59 500.96,7.91 502.19,7.26">
        <request index="0" response="00" foes="00" cont="0"/>
        <request index="1" response="00" foes="00" cont="0"/>
    </junction>
    <junction id="n2" type="dead_end" x="1000.00" y="7.00" incLanes="e1_0 e1_1" intLanes="" shape="1000.00,0.00 1000.00,7.00"/>

    <connection from="e0" to="e1" fromLane="0" toLane="0" via=":n1_0_0" dir="s" state="M"/>
    <connection from="e0" to="e1" fromLane="1" toLane="1" via=":n1_0_1" dir="s" state="M"/>

    <connection from=":n1_0" to="e1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":n1_0" to="e1" fromLane="1" toLane="1" dir="s" state="M"/>

</net>
