<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="3.0"
  modelName="msd3"
  instantiationToken="{0a3df1ad-9119-4bb3-8b50-c4a09d40ca3d}"
  description="Mass-spring-damper m x'' = F - k x - c x' with exact port and dissipated energy (FMI 3.0 build of fmus/msd)"
  generationTool="cosim"
  variableNamingConvention="flat">

  <CoSimulation
    modelIdentifier="msd3"
    canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true"
    canSerializeFMUState="true"
    providesDirectionalDerivatives="false"
    hasEventMode="false"
    providesIntermediateUpdate="false"
    canReturnEarlyAfterIntermediateUpdate="false"/>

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

  <!-- Same variables and value references as fmus/msd (Integer -> Int32);
       they index the arrays in fmus/msd/sources/msd_model.c. -->
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous" unit="s" description="simulation time"/>
    <Float64 name="m" valueReference="1" causality="parameter" variability="tunable" start="1" unit="kg" min="0" description="mass"/>
    <Float64 name="k" valueReference="2" causality="parameter" variability="tunable" start="100" unit="N/m" description="spring stiffness"/>
    <Float64 name="c" valueReference="3" causality="parameter" variability="tunable" start="0.5" unit="N.s/m" description="viscous damping"/>
    <Float64 name="x0" valueReference="4" causality="parameter" variability="fixed" start="0.1" unit="m" description="initial position"/>
    <Float64 name="v0" valueReference="5" causality="parameter" variability="fixed" start="0" unit="m/s" description="initial velocity"/>
    <Float64 name="F" valueReference="6" causality="input" variability="continuous" start="0" unit="N" description="force on the mass (power into the block: F v)"/>
    <Float64 name="x" valueReference="7" causality="output" variability="continuous" initial="calculated" unit="m" description="position"/>
    <Float64 name="v" valueReference="8" causality="output" variability="continuous" initial="calculated" unit="m/s" description="velocity"/>
    <Float64 name="a" valueReference="9" causality="output" variability="continuous" initial="calculated" unit="m/s2" description="acceleration (F - k x - c v) / m, direct feedthrough from F"/>
    <Float64 name="E_stored" valueReference="10" causality="output" variability="continuous" initial="calculated" unit="J" description="stored energy 0.5 m v^2 + 0.5 k x^2"/>
    <Float64 name="E_dissipated" valueReference="11" causality="output" variability="continuous" initial="calculated" unit="J" description="dissipated energy, integral of c v^2 dt"/>
    <Float64 name="E_port" valueReference="12" causality="output" variability="continuous" initial="calculated" unit="J" description="energy in through the port, integral of F v dt"/>
    <Float64 name="der(x)" valueReference="13" causality="local" variability="continuous" initial="calculated" unit="m/s" derivative="7"/>
    <Float64 name="der(v)" valueReference="14" causality="local" variability="continuous" initial="calculated" unit="m/s2" derivative="8"/>
    <Float64 name="der(E_dissipated)" valueReference="15" causality="local" variability="continuous" initial="calculated" unit="W" derivative="11"/>
    <Float64 name="der(E_port)" valueReference="16" causality="local" variability="continuous" initial="calculated" unit="W" derivative="12"/>
    <Int32 name="n_substeps" valueReference="100" causality="parameter" variability="fixed" start="10" min="1" description="RK4 substeps per communication step"/>
    <Int32 name="n_steps" valueReference="101" causality="output" variability="discrete" initial="calculated" description="number of doSteps taken"/>
    <Boolean name="clamp_to_rest" valueReference="200" causality="parameter" variability="tunable" start="false" description="hold the mass: all derivatives zero"/>
    <Boolean name="moving" valueReference="201" causality="output" variability="discrete" initial="calculated" description="|v| greater than 1e-3 m/s"/>
  </ModelVariables>

  <ModelStructure>
    <Output valueReference="7" dependencies="7"/>
    <Output valueReference="8" dependencies="8"/>
    <Output valueReference="9" dependencies="6 7 8"/>
    <Output valueReference="10" dependencies="7 8"/>
    <Output valueReference="11" dependencies="11"/>
    <Output valueReference="12" dependencies="12"/>
    <Output valueReference="101" dependencies=""/>
    <Output valueReference="201" dependencies="8"/>
    <ContinuousStateDerivative valueReference="13" dependencies="8"/>
    <ContinuousStateDerivative valueReference="14" dependencies="6 7 8"/>
    <ContinuousStateDerivative valueReference="15" dependencies="8"/>
    <ContinuousStateDerivative valueReference="16" dependencies="6 8"/>
    <InitialUnknown valueReference="7" dependencies="4"/>
    <InitialUnknown valueReference="8" dependencies="5"/>
    <InitialUnknown valueReference="9" dependencies="1 2 3 4 5 6 200"/>
    <InitialUnknown valueReference="10" dependencies="1 2 4 5"/>
    <InitialUnknown valueReference="11" dependencies=""/>
    <InitialUnknown valueReference="12" dependencies=""/>
    <InitialUnknown valueReference="13" dependencies="5 200"/>
    <InitialUnknown valueReference="14" dependencies="1 2 3 4 5 6 200"/>
    <InitialUnknown valueReference="15" dependencies="3 5 200"/>
    <InitialUnknown valueReference="16" dependencies="5 6 200"/>
    <InitialUnknown valueReference="101" dependencies=""/>
    <InitialUnknown valueReference="201" dependencies="5"/>
  </ModelStructure>

  <!-- What cosim's energy audit needs to know (cosim/fmu/energy_annotation.py). -->
  <Annotations>
    <Annotation type="cosim">
      <Energy stored="E_stored" dissipated="E_dissipated" passiveOnePort="true">
        <PowerPort name="flange" kind="LinearMechanicalPort" effort="F" flow="v" energy="E_port"/>
      </Energy>
    </Annotation>
  </Annotations>
</fmiModelDescription>
