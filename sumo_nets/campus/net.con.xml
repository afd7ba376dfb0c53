<connections>
    <crossing node="J_cc" edges="r8a -r8a" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r3b -r3b" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r5b -r5b" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r7a -r7a" priority="true" width="4.00"/>
    <crossing node="r2_split" edges="r2b -r2b" priority="true" width="3.01"/>
    <crossing node="r1_split" edges="r1ba -r1ba" priority="true" width="3.00"/>
</connections>
