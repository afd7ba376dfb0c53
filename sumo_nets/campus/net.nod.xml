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
    <node id="r3_split" x="150.000" y="205.500" type="priority"/>
    <node id="r5_split" x="94.500" y="150.000" type="priority"/>
    <node id="r6_split" x="40.000" y="76.683" type="priority"/>
    <node id="r6b_split" x="77.137" y="40.132" type="priority"/>
    <node id="r7_split" x="204.500" y="150.000" type="priority"/>
    <node id="r8_split" x="150.000" y="95.500" type="priority"/>
    <node id="r10_split" x="260.000" y="76.683" type="priority"/>
    <node id="r10b_split" x="222.863" y="40.132" type="priority"/>
    <node id="r1b_split" x="69.975" y="260.000" type="priority"/>
    <node id="r1bb_split" x="40.127" y="219.831" type="priority"/>
    <node id="r2ab_split" x="259.873" y="219.725" type="priority"/>
</nodes>
