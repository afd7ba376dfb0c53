<nodes>
    <node id="n0" x="150.227" y="299.800" type="dead_end"/>
    <node id="n5" x="299.800" y="150.227" type="dead_end"/>
    <node id="n6" x="-0.000" y="150.000" type="dead_end"/>
    <node id="n8" x="149.771" y="0.000" type="dead_end"/>
    <node id="J_sc" x="150.000" y="40.000" type="priority"/>
    <node id="J_cw" x="40.000" y="150.000" type="priority"/>
    <node id="J_cc" x="150.000" y="150.000" type="traffic_light"/>
    <node id="J_ce" x="260.000" y="150.000" type="priority_stop"/>
    <node id="J_nc" x="150.000" y="260.000" type="priority_stop"/>
    <node id="r2_split" x="259.983" y="159.500" type="priority"/>
    <node id="r1_split" x="140.500" y="260.000" type="priority"/>
    <node id="r2a_split" x="240.000" y="260.000" type="priority"/>
    <node id="r2aa_split" x="205.000" y="260.000" type="priority"/>
</nodes>
