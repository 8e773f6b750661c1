<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="bouncing_ball"
  guid="{3c4f6a2e-8d1b-4b7e-9f0a-6e2d5c1b7a90}"
  description="A ball falling onto the ground at h = 0 and bouncing with restitution e: a state event per bounce"
  generationTool="cosim"
  variableNamingConvention="flat"
  numberOfEventIndicators="1">

  <ModelExchange
    modelIdentifier="bouncing_ball"
    completedIntegratorStepNotNeeded="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_cosim.c"/>
      <File name="cosim_core.c"/>
      <File name="bouncing_ball_model.c"/>
    </SourceFiles>
  </ModelExchange>

  <UnitDefinitions>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="1/s"><BaseUnit s="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="errors"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logAll" description="debug messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>

  <!-- Value references index the arrays in sources/bouncing_ball_model.c
       (Real 0.., Integer 100.., Boolean 200..). -->
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="simulation time">
      <Real unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="h0" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="initial height">
      <Real unit="m" start="1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="v0" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="initial velocity (up positive)">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="g" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="gravity">
      <Real unit="m/s2" start="9.81" min="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="e" valueReference="4" causality="parameter" variability="tunable" initial="exact" description="coefficient of restitution">
      <Real start="0.7" min="0" max="1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="v_min" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="below this rebound speed the ball rests on the ground">
      <Real unit="m/s" start="0.1" min="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="h" valueReference="6" causality="output" variability="continuous" initial="calculated" description="height above the ground">
      <Real unit="m"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="v" valueReference="7" causality="output" variability="continuous" initial="calculated" description="velocity (up positive)">
      <Real unit="m/s"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="der(h)" valueReference="8" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="7"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="der(v)" valueReference="9" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="8"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="t_bounce" valueReference="10" causality="output" variability="discrete" initial="calculated" description="time of the last bounce (the event instant the importer located; -1 before the first)">
      <Real unit="s"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="drag" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="linear air drag d: der(v) = -g - d v">
      <Real unit="1/s" start="0" min="0"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="t_kick" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="time of a kick (a time event); negative: none">
      <Real unit="s" start="-1"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="v_kick" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="velocity the kick adds">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="n_substeps" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="unused (the interface's substep count; model exchange only)">
      <Integer start="1" min="1"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="n_bounces" valueReference="101" causality="output" variability="discrete" initial="calculated" description="bounces so far">
      <Integer/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="resting" valueReference="200" causality="output" variability="discrete" initial="calculated" description="the rebound fell below v_min: the ball lies on the ground">
      <Boolean/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="kicked" valueReference="201" causality="output" variability="discrete" initial="calculated" description="the kick has happened">
      <Boolean/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="7" dependencies="7"/>
      <Unknown index="8" dependencies="8"/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
    </Outputs>
    <Derivatives>
      <Unknown index="9" dependencies="8"/>
      <Unknown index="10" dependencies="8"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="7" dependencies="2"/>
      <Unknown index="8" dependencies="3"/>
      <Unknown index="9" dependencies="3"/>
      <Unknown index="10" dependencies="3 4 12"/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
      <Unknown index="18" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
