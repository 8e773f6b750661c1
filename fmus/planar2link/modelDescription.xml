<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="planar2link"
  guid="{a1a9db25-6ca9-431c-86e0-645be818faa8}"
  description="Two-link planar arm (horizontal plane, no gravity), M(q) qdd + C(q, qd) qd + friction = tau + J^T F, with exact port and dissipated energy"
  generationTool="cosim"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="planar2link"
    completedIntegratorStepNotNeeded="true"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="false">
    <SourceFiles>
      <File name="fmi2_cosim.c"/>
      <File name="cosim_core.c"/>
      <File name="planar2link_model.c"/>
    </SourceFiles>
  </ModelExchange>

  <CoSimulation
    modelIdentifier="planar2link"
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
      <File name="planar2link_model.c"/>
    </SourceFiles>
  </CoSimulation>

  <UnitDefinitions>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="W"><BaseUnit kg="1" m="2" s="-3"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/></Unit>
    <Unit name="rad/s"><BaseUnit s="-1" rad="1"/></Unit>
    <Unit name="rad/s2"><BaseUnit s="-2" rad="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusError" description="errors"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logAll" description="debug messages"/>
  </LogCategories>

  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.001"/>

  <!-- What cosim's energy audit needs to know, so that any diagram using this FMU
       gets it without YAML (cosim/fmu/energy_annotation.py): kinetic and friction
       energy, and each port's exact power integral (RK4 inside the step). -->
  <VendorAnnotations>
    <Tool name="cosim">
      <Energy stored="E_kinetic" dissipated="E_dissipated">
        <PowerPort name="actuator" kind="AngularMechanicalPort" effort="tau_1 tau_2"
                   flow="qd_1 qd_2" energy="E_actuator"/>
        <PowerPort name="tip" kind="LinearMechanicalPort" effort="F_x F_y" flow="v_x v_y"
                   energy="E_tip"/>
      </Energy>
    </Tool>
  </VendorAnnotations>

  <!-- Value references are unique across types (Real 0.., Integer 100..); they index
       the arrays in sources/planar2link_model.c. Defaults: the master robot of
       Lee and Li, Section VI (/work/shared/PAPER_NOTES.md item 2).
       States: q_1, q_2, qd_1, qd_2, E_dissipated, E_actuator, E_tip.
       No output depends directly on an input (see ModelStructure). -->
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="time" valueReference="0" causality="independent" variability="continuous" description="simulation time">
      <Real unit="s"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="a" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="inertia parameter a: M11 = a + 2 b cos q2 (default: Lee and Li master)">
      <Real unit="kg.m2" start="0.0889" min="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="b" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="inertia parameter b: M12 = d + b cos q2">
      <Real unit="kg.m2" start="0.0072"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="d" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="inertia parameter d: M22 = d">
      <Real unit="kg.m2" start="0.0113" min="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="l1" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="length of link 1">
      <Real unit="m" start="0.14" min="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="l2" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="length of link 2">
      <Real unit="m" start="0.14" min="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="viscous_1" valueReference="6" causality="parameter" variability="tunable" initial="exact" description="viscous friction coefficient of joint 1">
      <Real unit="N.m.s/rad" start="0" min="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="viscous_2" valueReference="7" causality="parameter" variability="tunable" initial="exact" description="viscous friction coefficient of joint 2">
      <Real unit="N.m.s/rad" start="0" min="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="coulomb_1" valueReference="8" causality="parameter" variability="tunable" initial="exact" description="Coulomb friction of joint 1, smoothed: coulomb_1 tanh(qd_1 / v_eps)">
      <Real unit="N.m" start="0" min="0"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="coulomb_2" valueReference="9" causality="parameter" variability="tunable" initial="exact" description="Coulomb friction of joint 2, smoothed: coulomb_2 tanh(qd_2 / v_eps)">
      <Real unit="N.m" start="0" min="0"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="v_eps" valueReference="10" causality="parameter" variability="tunable" initial="exact" description="Coulomb smoothing velocity: friction is Fc tanh(qd / v_eps), no stiction">
      <Real unit="rad/s" start="0.001" min="0"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="q0_1" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="initial angle of joint 1">
      <Real unit="rad" start="0.3"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="q0_2" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="initial angle of joint 2 (relative to link 1)">
      <Real unit="rad" start="1.2"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="qd0_1" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="initial velocity of joint 1">
      <Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="qd0_2" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="initial velocity of joint 2">
      <Real unit="rad/s" start="0"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="tau_1" valueReference="15" causality="input" variability="continuous" description="actuator torque on joint 1 (power into the block: tau . qd)">
      <Real unit="N.m" start="0"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="tau_2" valueReference="16" causality="input" variability="continuous" description="actuator torque on joint 2">
      <Real unit="N.m" start="0"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="F_x" valueReference="17" causality="input" variability="continuous" description="force applied at the tip, x (power into the block: F . v)">
      <Real unit="N" start="0"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="F_y" valueReference="18" causality="input" variability="continuous" description="force applied at the tip, y">
      <Real unit="N" start="0"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="q_1" valueReference="19" causality="output" variability="continuous" initial="calculated" description="joint angle 1 (state)">
      <Real unit="rad"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="q_2" valueReference="20" causality="output" variability="continuous" initial="calculated" description="joint angle 2, relative to link 1 (state)">
      <Real unit="rad"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="qd_1" valueReference="21" causality="output" variability="continuous" initial="calculated" description="joint velocity 1 (state)">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="qd_2" valueReference="22" causality="output" variability="continuous" initial="calculated" description="joint velocity 2 (state)">
      <Real unit="rad/s"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="p_x" valueReference="23" causality="output" variability="continuous" initial="calculated" description="tip position x = l1 cos q1 + l2 cos(q1 + q2)">
      <Real unit="m"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="p_y" valueReference="24" causality="output" variability="continuous" initial="calculated" description="tip position y = l1 sin q1 + l2 sin(q1 + q2)">
      <Real unit="m"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="v_x" valueReference="25" causality="output" variability="continuous" initial="calculated" description="tip velocity x, (J qd)_x">
      <Real unit="m/s"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="v_y" valueReference="26" causality="output" variability="continuous" initial="calculated" description="tip velocity y, (J qd)_y">
      <Real unit="m/s"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="E_kinetic" valueReference="27" causality="output" variability="continuous" initial="calculated" description="kinetic energy 0.5 qd^T M(q) qd">
      <Real unit="J"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="E_dissipated" valueReference="28" causality="output" variability="continuous" initial="calculated" description="energy dissipated by joint friction, integral of tau_f . qd dt (state, non-decreasing)">
      <Real unit="J"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="E_actuator" valueReference="29" causality="output" variability="continuous" initial="calculated" description="energy in through the actuator port, integral of tau . qd dt (state)">
      <Real unit="J"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="E_tip" valueReference="30" causality="output" variability="continuous" initial="calculated" description="energy in through the tip port, integral of F . v dt (state)">
      <Real unit="J"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="der(q_1)" valueReference="31" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="20"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="der(q_2)" valueReference="32" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s" derivative="21"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="der(qd_1)" valueReference="33" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="22"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="der(qd_2)" valueReference="34" causality="local" variability="continuous" initial="calculated">
      <Real unit="rad/s2" derivative="23"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="der(E_dissipated)" valueReference="35" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="29"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="der(E_actuator)" valueReference="36" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="30"/></ScalarVariable>
    <!-- 38 --><ScalarVariable name="der(E_tip)" valueReference="37" causality="local" variability="continuous" initial="calculated">
      <Real unit="W" derivative="31"/></ScalarVariable>
    <!-- 39 --><ScalarVariable name="n_substeps" valueReference="100" causality="parameter" variability="fixed" initial="exact" description="RK4 substeps per communication step (co-simulation)">
      <Integer start="10" min="1"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="20" dependencies="20"/>
      <Unknown index="21" dependencies="21"/>
      <Unknown index="22" dependencies="22"/>
      <Unknown index="23" dependencies="23"/>
      <Unknown index="24" dependencies="20 21"/>
      <Unknown index="25" dependencies="20 21"/>
      <Unknown index="26" dependencies="20 21 22 23"/>
      <Unknown index="27" dependencies="20 21 22 23"/>
      <Unknown index="28" dependencies="21 22 23"/>
      <Unknown index="29" dependencies="29"/>
      <Unknown index="30" dependencies="30"/>
      <Unknown index="31" dependencies="31"/>
    </Outputs>
    <Derivatives>
      <Unknown index="32" dependencies="22"/>
      <Unknown index="33" dependencies="23"/>
      <Unknown index="34" dependencies="16 17 18 19 20 21 22 23"/>
      <Unknown index="35" dependencies="16 17 18 19 20 21 22 23"/>
      <Unknown index="36" dependencies="22 23"/>
      <Unknown index="37" dependencies="16 17 22 23"/>
      <Unknown index="38" dependencies="18 19 20 21 22 23"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="20" dependencies="12"/>
      <Unknown index="21" dependencies="13"/>
      <Unknown index="22" dependencies="14"/>
      <Unknown index="23" dependencies="15"/>
      <Unknown index="24" dependencies="5 6 12 13"/>
      <Unknown index="25" dependencies="5 6 12 13"/>
      <Unknown index="26" dependencies="5 6 12 13 14 15"/>
      <Unknown index="27" dependencies="5 6 12 13 14 15"/>
      <Unknown index="28" dependencies="2 3 4 13 14 15"/>
      <Unknown index="29" dependencies=""/>
      <Unknown index="30" dependencies=""/>
      <Unknown index="31" dependencies=""/>
      <Unknown index="32" dependencies="14"/>
      <Unknown index="33" dependencies="15"/>
      <Unknown index="34" dependencies="2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19"/>
      <Unknown index="35" dependencies="2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19"/>
      <Unknown index="36" dependencies="7 8 9 10 11 14 15"/>
      <Unknown index="37" dependencies="14 15 16 17"/>
      <Unknown index="38" dependencies="5 6 12 13 14 15 18 19"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
