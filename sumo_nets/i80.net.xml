<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-13T21:30:05.923774+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="i80.nod.xml"/>
        <edge-files value="i80.edg.xml"/>
    </input>

    <output>
        <precision value="4"/>
        <output-file value="../i80.net.xml"/>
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

    <location netOffset="0.0000,0.0000" convBoundary="0.0000,0.0000,502.9200,21.9456" origBoundary="0.0000,0.0000,502.9200,21.9456" projParameter="!"/>

    <edge id="i80" from="main_in" to="main_out" priority="-1">
        <lane id="i80_0" index="0" speed="29.0600" length="502.9200" width="3.6576" shape="0.0000,1.8288 502.9200,1.8288"/>
        <lane id="i80_1" index="1" speed="29.0600" length="502.9200" width="3.6576" shape="0.0000,5.4864 502.9200,5.4864"/>
        <lane id="i80_2" index="2" speed="29.0600" length="502.9200" width="3.6576" shape="0.0000,9.1440 502.9200,9.1440"/>
        <lane id="i80_3" index="3" speed="29.0600" length="502.9200" width="3.6576" shape="0.0000,12.8016 502.9200,12.8016"/>
        <lane id="i80_4" index="4" speed="29.0600" length="502.9200" width="3.6576" shape="0.0000,16.4592 502.9200,16.4592"/>
        <lane id="i80_5" index="5" speed="29.0600" length="502.9200" width="3.6576" shape="0.0000,20.1168 502.9200,20.1168"/>
    </edge>
    <edge id="i80_ramp" from="ramp_in" to="ramp_end" priority="-1">
        <lane id="i80_ramp_0" index="0" speed="29.0600" length="219.4560" width="3.6576" shape="0.0000,-1.8288 219.4560,-1.8288"/>
    </edge>

    <junction id="main_in" type="dead_end" x="0.0000" y="21.9456" incLanes="" intLanes="" shape="0.0000,21.9456 0.0000,-0.0000"/>
    <junction id="main_out" type="dead_end" x="502.9200" y="21.9456" incLanes="i80_0 i80_1 i80_2 i80_3 i80_4 i80_5" intLanes="" shape="502.9200,-0.0000 502.9200,21.9456"/>
    <junction id="ramp_end" type="dead_end" x="219.4560" y="0.0000" incLanes="i80_ramp_0" intLanes="" shape="219.4560,-3.6576 219.4560,0.0000"/>
    <junction id="ramp_in" type="dead_end" x="0.0000" y="0.0000" incLanes="" intLanes="" shape="0.0000,0.0000 0.0000,-3.6576"/>

</net>
