<edges>
    <edge id="r0" from="n0" to="J_nc" priority="1" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.227,299.800 150.000,260.000"/>
    <edge id="-r0" from="J_nc" to="n0" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 150.227,299.800"/>
    <edge id="r4" from="J_cw" to="n6" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 -0.000,150.000"/>
    <edge id="-r4" from="n6" to="J_cw" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="-0.000,150.000 40.000,150.000"/>
    <edge id="r9" from="J_ce" to="n5" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 299.800,150.227"/>
    <edge id="-r9" from="n5" to="J_ce" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="299.800,150.227 260.000,150.000"/>
    <edge id="r11" from="J_sc" to="n8" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 149.771,0.000"/>
    <edge id="-r11" from="n8" to="J_sc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="149.771,0.000 150.000,40.000"/>
    <edge id="r2b" from="r2_split" to="J_ce" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="259.983,159.500 260.000,150.000"/>
    <edge id="-r2b" from="J_ce" to="r2_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 259.983,159.500"/>
    <edge id="r1a" from="J_nc" to="r1_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 140.500,260.000"/>
    <edge id="-r1a" from="r1_split" to="J_nc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="140.500,260.000 150.000,260.000"/>
    <edge id="r2aaa" from="J_nc" to="r2aa_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 205.000,260.000"/>
    <edge id="-r2aaa" from="r2aa_split" to="J_nc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="205.000,260.000 150.000,260.000"/>
    <edge id="r2aab" from="r2aa_split" to="r2a_split" priority="2" numLanes="1" speed="2.778" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="205.000,260.000 240.000,260.000"/>
    <edge id="-r2aab" from="r2a_split" to="r2aa_split" priority="2" numLanes="1" speed="2.778" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="240.000,260.000 205.000,260.000"/>
    <edge id="r3a" from="J_nc" to="r3_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,260.000 150.000,205.500"/>
    <edge id="-r3a" from="r3_split" to="J_nc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,205.500 150.000,260.000"/>
    <edge id="r3b" from="r3_split" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,205.500 150.000,150.000"/>
    <edge id="-r3b" from="J_cc" to="r3_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 150.000,205.500"/>
    <edge id="r5a" from="J_cw" to="r5_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 94.500,150.000"/>
    <edge id="-r5a" from="r5_split" to="J_cw" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="94.500,150.000 40.000,150.000"/>
    <edge id="r5b" from="r5_split" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="94.500,150.000 150.000,150.000"/>
    <edge id="-r5b" from="J_cc" to="r5_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 94.500,150.000"/>
    <edge id="r6a" from="J_cw" to="r6_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 40.000,76.683"/>
    <edge id="-r6a" from="r6_split" to="J_cw" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.000,76.683 40.000,150.000"/>
    <edge id="r6ba" from="r6_split" to="r6b_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.000,76.683 40.000,40.200 77.137,40.132"/>
    <edge id="-r6ba" from="r6b_split" to="r6_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="77.137,40.132 40.000,40.200 40.000,76.683"/>
    <edge id="r6bb" from="r6b_split" to="J_sc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="77.137,40.132 150.000,40.000"/>
    <edge id="-r6bb" from="J_sc" to="r6b_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 77.137,40.132"/>
    <edge id="r7a" from="J_cc" to="r7_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 204.500,150.000"/>
    <edge id="-r7a" from="r7_split" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="204.500,150.000 150.000,150.000"/>
    <edge id="r7b" from="r7_split" to="J_ce" priority="1" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="204.500,150.000 260.000,150.000"/>
    <edge id="-r7b" from="J_ce" to="r7_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 204.500,150.000"/>
    <edge id="r8a" from="J_cc" to="r8_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,150.000 150.000,95.500"/>
    <edge id="-r8a" from="r8_split" to="J_cc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,95.500 150.000,150.000"/>
    <edge id="r8b" from="r8_split" to="J_sc" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,95.500 150.000,40.000"/>
    <edge id="-r8b" from="J_sc" to="r8_split" priority="2" numLanes="2" speed="8.333" width="2.550" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 150.000,95.500"/>
    <edge id="r10a" from="J_ce" to="r10_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="260.000,150.000 260.000,76.683"/>
    <edge id="-r10a" from="r10_split" to="J_ce" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="260.000,76.683 260.000,150.000"/>
    <edge id="r10ba" from="r10_split" to="r10b_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="260.000,76.683 260.000,40.200 222.863,40.132"/>
    <edge id="-r10ba" from="r10b_split" to="r10_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="222.863,40.132 260.000,40.200 260.000,76.683"/>
    <edge id="r10bb" from="r10b_split" to="J_sc" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="222.863,40.132 150.000,40.000"/>
    <edge id="-r10bb" from="J_sc" to="r10b_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="150.000,40.000 222.863,40.132"/>
    <edge id="r1ba" from="r1_split" to="r1b_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="140.500,260.000 69.975,260.000"/>
    <edge id="-r1ba" from="r1b_split" to="r1_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="69.975,260.000 140.500,260.000"/>
    <edge id="r1bba" from="r1b_split" to="r1bb_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="69.975,260.000 40.200,260.000 40.127,219.831"/>
    <edge id="-r1bba" from="r1bb_split" to="r1b_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.127,219.831 40.200,260.000 69.975,260.000"/>
    <edge id="r1bbb" from="r1bb_split" to="J_cw" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.127,219.831 40.000,150.000"/>
    <edge id="-r1bbb" from="J_cw" to="r1bb_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="40.000,150.000 40.127,219.831"/>
    <edge id="r2aba" from="r2a_split" to="r2ab_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="240.000,260.000 259.800,260.000 259.873,219.725"/>
    <edge id="-r2aba" from="r2ab_split" to="r2a_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="259.873,219.725 259.800,260.000 240.000,260.000"/>
    <edge id="r2abb" from="r2ab_split" to="r2_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="259.873,219.725 259.983,159.500"/>
    <edge id="-r2abb" from="r2_split" to="r2ab_split" priority="2" numLanes="1" speed="8.333" width="3.100" spreadType="right" sidewalkWidth="2.00" shape="259.983,159.500 259.873,219.725"/>
</edges>
