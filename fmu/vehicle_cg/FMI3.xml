<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="vehicle_cg" instantiationToken="{9d4e2b71-3a6c-4f08-b5e2-7c1a9f3d6e84}"
  description="The seed simulator car (gnc-cosim), reporting its centre-of-gravity pose; wheelbase as lf + lr"
  generationTool="gnc-cosim fmu/" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="vehicle_cg" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true" canReturnEarlyAfterIntermediateUpdate="false"/>
  <UnitDefinitions>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category name="logEvents" description="events such as the battery running empty"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusError" description="errors"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="simulation time"/>
    <Float64 name="v_cmd" valueReference="1" causality="input" variability="continuous" unit="m/s" start="0" description="requested speed (clamped to [0, v_max]; no reverse)"/>
    <Float64 name="steer_rate_cmd" valueReference="2" causality="input" variability="continuous" unit="rad/s" start="0" description="requested steering-angle rate (clamped to +-steer_rate_max)"/>
    <Float64 name="mu" valueReference="3" causality="input" variability="continuous" start="0.7" description="road friction coefficient (0.7 dry, 0.5 wet)"/>
    <Float64 name="x" valueReference="4" causality="output" variability="continuous" initial="calculated" unit="m" description="centre-of-gravity x, world frame (east)"/>
    <Float64 name="y" valueReference="5" causality="output" variability="continuous" initial="calculated" unit="m" description="centre-of-gravity y, world frame (north)"/>
    <Float64 name="theta" valueReference="6" causality="output" variability="continuous" initial="calculated" unit="rad" description="heading, CCW from +x, wrapped to (-pi, pi]"/>
    <Float64 name="phi" valueReference="7" causality="output" variability="continuous" initial="calculated" unit="rad" description="steering angle"/>
    <Float64 name="v" valueReference="8" causality="output" variability="continuous" initial="calculated" unit="m/s" description="speed"/>
    <Float64 name="a" valueReference="9" causality="output" variability="continuous" initial="calculated" unit="m/s2" description="mean acceleration over the last communication step"/>
    <Float64 name="energy" valueReference="10" causality="output" variability="continuous" initial="calculated" unit="J" description="energy left in the battery"/>
    <Float64 name="power" valueReference="11" causality="output" variability="continuous" initial="calculated" unit="W" description="mean power drawn over the last communication step"/>
    <Float64 name="x0" valueReference="12" causality="parameter" variability="fixed" initial="exact" unit="m" start="0" description="initial centre-of-gravity x"/>
    <Float64 name="y0" valueReference="13" causality="parameter" variability="fixed" initial="exact" unit="m" start="0" description="initial centre-of-gravity y"/>
    <Float64 name="theta0" valueReference="14" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0" description="initial heading"/>
    <Float64 name="energy0" valueReference="15" causality="parameter" variability="fixed" initial="exact" unit="J" start="5000000" description="initial battery energy"/>
    <Float64 name="lf" valueReference="16" causality="parameter" variability="fixed" initial="exact" unit="m" start="1.1" description="centre of gravity to the front axle"/>
    <Float64 name="mass" valueReference="17" causality="parameter" variability="fixed" initial="exact" unit="kg" start="810" description="vehicle mass"/>
    <Float64 name="P0" valueReference="18" causality="parameter" variability="fixed" initial="exact" unit="W" start="1000" description="idle power drawn at all times"/>
    <Float64 name="a_max" valueReference="19" causality="parameter" variability="fixed" initial="exact" unit="m/s2" start="3.3" description="maximum acceleration"/>
    <Float64 name="v_max" valueReference="20" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="5.555555555555555" description="maximum speed"/>
    <Float64 name="phi_max" valueReference="21" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0.7853981633974483" description="steering-angle limit"/>
    <Float64 name="steer_rate_max" valueReference="22" causality="parameter" variability="fixed" initial="exact" unit="rad/s" start="1.5" description="steering-rate limit"/>
    <Float64 name="g" valueReference="23" causality="parameter" variability="fixed" initial="exact" unit="m/s2" start="9.81" description="gravity (braking deceleration is mu g)"/>
    <Float64 name="v0" valueReference="24" causality="parameter" variability="fixed" initial="exact" unit="m/s" start="0" description="initial speed"/>
    <Float64 name="phi0" valueReference="25" causality="parameter" variability="fixed" initial="exact" unit="rad" start="0" description="initial steering angle"/>
    <Float64 name="lr" valueReference="26" causality="parameter" variability="fixed" initial="exact" unit="m" start="1.1" description="centre of gravity to the rear axle (the reported pose is this far ahead of it)"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="4"/>
    <Output valueReference="5"/>
    <Output valueReference="6"/>
    <Output valueReference="7"/>
    <Output valueReference="8"/>
    <Output valueReference="9"/>
    <Output valueReference="10"/>
    <Output valueReference="11"/>
    <InitialUnknown valueReference="4"/>
    <InitialUnknown valueReference="5"/>
    <InitialUnknown valueReference="6"/>
    <InitialUnknown valueReference="7"/>
    <InitialUnknown valueReference="8"/>
    <InitialUnknown valueReference="9"/>
    <InitialUnknown valueReference="10"/>
    <InitialUnknown valueReference="11"/>
  </ModelStructure>
</fmiModelDescription>
