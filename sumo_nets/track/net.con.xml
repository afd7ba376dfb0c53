<connections>
    <crossing node="r2_split" edges="r2b -r2b" priority="true" width="4.00"/>
</connections>
