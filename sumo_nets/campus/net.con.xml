<connections>
    <crossing node="J_cc" edges="r8 -r8" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r3 -r3" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r5 -r5" priority="true" width="4.00"/>
    <crossing node="J_cc" edges="r7 -r7" priority="true" width="4.00"/>
    <crossing node="J_ce" edges="r2b -r2b" priority="true" width="3.01"/>
    <crossing node="J_nc" edges="r1 -r1" priority="true" width="3.00"/>
</connections>
