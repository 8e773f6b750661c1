<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="msd"
  guid="{7fa31a07-3637-496f-98eb-fc6177d81192}"
  description="Mass-spring-damper m x'' = F - k x - c x' with exact port and dissipated energy"
  generationTool="cosim"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="msd"
    completedIntegratorStepNotNeeded="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_cosim.c"/>
      <File name="cosim_core.c"/>
      <File name="msd_model.c"/>
    </SourceFiles>
  </ModelExchange>

  <CoSimulation
    modelIdentifier="msd"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_cosim.c"/>
      <File name="cosim_core.c"/>
      <File name="msd_model.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="errors"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logAll" description="debug messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.001"/>

  <!-- What cosim's energy audit needs to know, so that any diagram using this FMU
       gets it without YAML (cosim/fmu/energy_annotation.py): the flange's exact
       port-power integral E_port, and a passive one-port. -->
  <VendorAnnotations>
    <Tool name="cosim">
      <Energy stored="E_stored" dissipated="E_dissipated" passiveOnePort="true">
        <PowerPort name="flange" kind="LinearMechanicalPort" effort="F" flow="v" energy="E_port"/>
      </Energy>
    </Tool>
  </VendorAnnotations>

  <!-- Value references are unique across types (Real 0.., Integer 100.., Boolean 200..)
       and equal those of fmus/msd3; they index the arrays in sources/msd_model.c. -->
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="simulation time">
      <Real unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="m" valueReference="1" causality="parameter" variability="tunable" initial="exact" description="mass">
      <Real unit="kg" start="1" min="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="k" valueReference="2" causality="parameter" variability="tunable" initial="exact" description="spring stiffness">
      <Real unit="N/m" start="100"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="c" valueReference="3" causality="parameter" variability="tunable" initial="exact" description="viscous damping">
      <Real unit="N.s/m" start="0.5"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="x0" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="initial position">
      <Real unit="m" start="0.1"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="v0" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="initial velocity">
      <Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="F" valueReference="6" causality="input" variability="continuous" description="force on the mass (power into the block: F v)">
      <Real unit="N" start="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="x" valueReference="7" causality="output" variability="continuous" initial="calculated" description="position">
      <Real unit="m"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="v" valueReference="8" causality="output" variability="continuous" initial="calculated" description="velocity">
      <Real unit="m/s"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="a" valueReference="9" causality="output" variability="continuous" initial="calculated" description="acceleration (F - k x - c v) / m, direct feedthrough from F">
      <Real unit="m/s2"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="E_stored" valueReference="10" causality="output" variability="continuous" initial="calculated" description="stored energy 0.5 m v^2 + 0.5 k x^2">
      <Real unit="J"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="E_dissipated" valueReference="11" causality="output" variability="continuous" initial="calculated" description="dissipated energy, integral of c v^2 dt">
      <Real unit="J"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="E_port" valueReference="12" causality="output" variability="continuous" initial="calculated" description="energy in through the port, integral of F v dt">
      <Real unit="J"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="der(x)" valueReference="13" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s" derivative="8"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="der(v)" valueReference="14" causality="local" variability="continuous" initial="calculated">
      <Real unit="m/s2" derivative="9"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="der(E_dissipated)" valueReference="15" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="12"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="der(E_port)" valueReference="16" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="13"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="n_substeps" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="RK4 substeps per communication step (co-simulation)">
      <Integer start="10" min="1"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="n_steps" valueReference="101" causality="output" variability="discrete" initial="calculated" description="number of doSteps taken (ME: completed integrator steps)">
      <Integer/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="clamp_to_rest" valueReference="200" causality="parameter" variability="tunable" initial="exact" description="hold the mass: all derivatives zero">
      <Boolean start="false"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="moving" valueReference="201" causality="output" variability="discrete" initial="calculated" description="|v| greater than 1e-3 m/s">
      <Boolean/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="8" dependencies="8"/>
      <Unknown index="9" dependencies="9"/>
      <Unknown index="10" dependencies="7 8 9"/>
      <Unknown index="11" dependencies="8 9"/>
      <Unknown index="12" dependencies="12"/>
      <Unknown index="13" dependencies="13"/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="21" dependencies="9"/>
    </Outputs>
    <Derivatives>
      <Unknown index="14" dependencies="9"/>
      <Unknown index="15" dependencies="7 8 9"/>
      <Unknown index="16" dependencies="9"/>
      <Unknown index="17" dependencies="7 9"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="8" dependencies="5"/>
      <Unknown index="9" dependencies="6"/>
      <Unknown index="10" dependencies="2 3 4 5 6 7 20"/>
      <Unknown index="11" dependencies="2 3 5 6"/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies="6 20"/>
      <Unknown index="15" dependencies="2 3 4 5 6 7 20"/>
      <Unknown index="16" dependencies="4 6 20"/>
      <Unknown index="17" dependencies="6 7 20"/>
      <Unknown index="19" dependencies=""/>
      <Unknown index="21" dependencies="6"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
