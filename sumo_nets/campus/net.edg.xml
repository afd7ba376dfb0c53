<edges>
    <edge id="r0" from="n0" to="J_nc" priority="1" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.227,299.800 150.000,260.000"/>
    <edge id="-r0" from="J_nc" to="n0" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 150.227,299.800"/>
    <edge id="r3" from="J_nc" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 150.000,150.000"/>
    <edge id="-r3" from="J_cc" to="J_nc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 150.000,260.000"/>
    <edge id="r4" from="J_cw" to="n6" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 -0.000,150.000"/>
    <edge id="-r4" from="n6" to="J_cw" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="-0.000,150.000 40.000,150.000"/>
    <edge id="r5" from="J_cw" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 150.000,150.000"/>
    <edge id="-r5" from="J_cc" to="J_cw" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 40.000,150.000"/>
    <edge id="r6" from="J_cw" to="J_sc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 40.000,40.200 150.000,40.000"/>
    <edge id="-r6" from="J_sc" to="J_cw" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 40.000,40.200 40.000,150.000"/>
    <edge id="r7" from="J_cc" to="J_ce" priority="1" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 260.000,150.000"/>
    <edge id="-r7" from="J_ce" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 150.000,150.000"/>
    <edge id="r8" from="J_cc" to="J_sc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 150.000,40.000"/>
    <edge id="-r8" from="J_sc" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 150.000,150.000"/>
    <edge id="r9" from="J_ce" to="n5" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 299.800,150.227"/>
    <edge id="-r9" from="n5" to="J_ce" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="299.800,150.227 260.000,150.000"/>
    <edge id="r10" from="J_ce" to="J_sc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 260.000,40.200 150.000,40.000"/>
    <edge id="-r10" from="J_sc" to="J_ce" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 260.000,40.200 260.000,150.000"/>
    <edge id="r11" from="J_sc" to="n8" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 149.771,0.000"/>
    <edge id="-r11" from="n8" to="J_sc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="149.771,0.000 150.000,40.000"/>
    <edge id="r2b" from="r2_split" to="J_ce" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="259.983,159.500 260.000,150.000"/>
    <edge id="-r2b" from="J_ce" to="r2_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 259.983,159.500"/>
    <edge id="r1a" from="J_nc" to="r1_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 140.500,260.000"/>
    <edge id="-r1a" from="r1_split" to="J_nc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="140.500,260.000 150.000,260.000"/>
    <edge id="r1b" from="r1_split" to="J_cw" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="140.500,260.000 40.200,260.000 40.000,150.000"/>
    <edge id="-r1b" from="J_cw" to="r1_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 40.200,260.000 140.500,260.000"/>
    <edge id="r2ab" from="r2a_split" to="r2_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="240.000,260.000 259.800,260.000 259.983,159.500"/>
    <edge id="-r2ab" from="r2_split" to="r2a_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="259.983,159.500 259.800,260.000 240.000,260.000"/>
    <edge id="r2aaa" from="J_nc" to="r2aa_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 205.000,260.000"/>
    <edge id="-r2aaa" from="r2aa_split" to="J_nc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="205.000,260.000 150.000,260.000"/>
    <edge id="r2aab" from="r2aa_split" to="r2a_split" priority="2" numLanes="1" speed="2.778" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="205.000,260.000 240.000,260.000"/>
    <edge id="-r2aab" from="r2a_split" to="r2aa_split" priority="2" numLanes="1" speed="2.778" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="240.000,260.000 205.000,260.000"/>
</edges>
