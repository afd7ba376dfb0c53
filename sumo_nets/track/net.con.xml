<connections>
    <crossing node="r2_split" edges="r2baa -r2baa" priority="true" width="4.00"/>
</connections>
