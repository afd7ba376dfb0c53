<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="vehicle_cg" guid="{9d4e2b71-3a6c-4f08-b5e2-7c1a9f3d6e84}"
  description="The seed simulator car (gnc-cosim), reporting its centre-of-gravity pose; wheelbase as lf + lr"
  generationTool="gnc-cosim fmu/" variableNamingConvention="flat" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="vehicle_cg" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
      <File name="model.c"/>
      <File name="fmi2.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="events such as the battery running empty"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <ScalarVariable name="v_cmd" valueReference="1" causality="input" variability="continuous" description="requested speed (clamped to [0, v_max]; no reverse)">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="steer_rate_cmd" valueReference="2" causality="input" variability="continuous" description="requested steering-angle rate (clamped to +-steer_rate_max)">
      <Real unit="rad/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="mu" valueReference="3" causality="input" variability="continuous" description="road friction coefficient (0.7 dry, 0.5 wet)">
      <Real start="0.7"/>
    </ScalarVariable>
    <ScalarVariable name="x" valueReference="4" causality="output" variability="continuous" initial="calculated" description="centre-of-gravity x, world frame (east)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="5" causality="output" variability="continuous" initial="calculated" description="centre-of-gravity y, world frame (north)">
      <Real unit="m"/>
    </ScalarVariable>
    <ScalarVariable name="theta" valueReference="6" causality="output" variability="continuous" initial="calculated" description="heading, CCW from +x, wrapped to (-pi, pi]">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="phi" valueReference="7" causality="output" variability="continuous" initial="calculated" description="steering angle">
      <Real unit="rad"/>
    </ScalarVariable>
    <ScalarVariable name="v" valueReference="8" causality="output" variability="continuous" initial="calculated" description="speed">
      <Real unit="m/s"/>
    </ScalarVariable>
    <ScalarVariable name="a" valueReference="9" causality="output" variability="continuous" initial="calculated" description="mean acceleration over the last communication step">
      <Real unit="m/s2"/>
    </ScalarVariable>
    <ScalarVariable name="energy" valueReference="10" causality="output" variability="continuous" initial="calculated" description="energy left in the battery">
      <Real unit="J"/>
    </ScalarVariable>
    <ScalarVariable name="power" valueReference="11" causality="output" variability="continuous" initial="calculated" description="mean power drawn over the last communication step">
      <Real unit="W"/>
    </ScalarVariable>
    <ScalarVariable name="x0" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="initial centre-of-gravity x">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="y0" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="initial centre-of-gravity y">
      <Real unit="m" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="theta0" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="initial heading">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="energy0" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="initial battery energy">
      <Real unit="J" start="5000000"/>
    </ScalarVariable>
    <ScalarVariable name="lf" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="centre of gravity to the front axle">
      <Real unit="m" start="1.1"/>
    </ScalarVariable>
    <ScalarVariable name="mass" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="vehicle mass">
      <Real unit="kg" start="810"/>
    </ScalarVariable>
    <ScalarVariable name="P0" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="idle power drawn at all times">
      <Real unit="W" start="1000"/>
    </ScalarVariable>
    <ScalarVariable name="a_max" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="maximum acceleration">
      <Real unit="m/s2" start="3.3"/>
    </ScalarVariable>
    <ScalarVariable name="v_max" valueReference="20" causality="parameter" variability="fixed" initial="exact" description="maximum speed">
      <Real unit="m/s" start="5.555555555555555"/>
    </ScalarVariable>
    <ScalarVariable name="phi_max" valueReference="21" causality="parameter" variability="fixed" initial="exact" description="steering-angle limit">
      <Real unit="rad" start="0.7853981633974483"/>
    </ScalarVariable>
    <ScalarVariable name="steer_rate_max" valueReference="22" causality="parameter" variability="fixed" initial="exact" description="steering-rate limit">
      <Real unit="rad/s" start="1.5"/>
    </ScalarVariable>
    <ScalarVariable name="g" valueReference="23" causality="parameter" variability="fixed" initial="exact" description="gravity (braking deceleration is mu g)">
      <Real unit="m/s2" start="9.81"/>
    </ScalarVariable>
    <ScalarVariable name="v0" valueReference="24" causality="parameter" variability="fixed" initial="exact" description="initial speed">
      <Real unit="m/s" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="phi0" valueReference="25" causality="parameter" variability="fixed" initial="exact" description="initial steering angle">
      <Real unit="rad" start="0"/>
    </ScalarVariable>
    <ScalarVariable name="lr" valueReference="26" causality="parameter" variability="fixed" initial="exact" description="centre of gravity to the rear axle (the reported pose is this far ahead of it)">
      <Real unit="m" start="1.1"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="4"/>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
      <Unknown index="11"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
