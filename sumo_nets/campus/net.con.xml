<connections>
    <crossing node="J_cc" edges="r8 -r8" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r3 -r3" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r5 -r5" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r7 -r7" priority="true" width="4.00"/>
    <crossing node="r2_split" edges="r2b -r2b" priority="true" width="3.01"/>
    <crossing node="r1_split" edges="r1b -r1b" priority="true" width="3.00"/>
</connections>
