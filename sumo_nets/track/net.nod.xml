<nodes>
    <node id="J_west" x="15.050" y="165.000" type="traffic_light"/>
    <node id="J_east" x="134.950" y="165.000" type="priority_stop"/>
    <node id="J_ring_west" x="49.950" y="165.000" type="priority"/>
    <node id="J_ring_east" x="100.000" y="165.000" type="priority"/>
    <node id="r2_split" x="15.040" y="140.000" type="priority"/>
    <node id="r2b_split" x="105.010" y="15.171" type="priority"/>
    <node id="r2ba_split" x="44.990" y="15.021" type="priority"/>
    <node id="r0_split" x="42.803" y="235.000" type="priority"/>
    <node id="r0b_split" x="107.198" y="235.000" type="priority"/>
    <node id="r2bb_split" x="134.983" y="79.538" type="priority"/>
    <node id="r2baa_split" x="15.012" y="66.402" type="priority"/>
</nodes>
