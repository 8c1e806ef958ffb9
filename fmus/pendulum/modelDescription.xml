<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="pendulum"
  guid="{6c3f1b0e-8a52-4d7e-9f1c-2b5a7e0d4c11}"
  description="Nonlinear cart-pendulum (upright at theta = pi), fixed-step RK4"
  generationTool="ncs"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="pendulum"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>

  <DefaultExperiment startTime="0" stopTime="5" stepSize="0.005"/>

  <ModelVariables>
    <!-- 1..4: the state, x = [y, y', phi, phi'] -->
    <ScalarVariable name="y" valueReference="0" causality="output" variability="continuous" initial="calculated" description="cart position (m)"><Real/></ScalarVariable>
    <ScalarVariable name="ydot" valueReference="1" causality="output" variability="continuous" initial="calculated" description="cart velocity (m/s)"><Real/></ScalarVariable>
    <ScalarVariable name="phi" valueReference="2" causality="output" variability="continuous" initial="calculated" description="angle from upright, theta - pi (rad)"><Real/></ScalarVariable>
    <ScalarVariable name="phidot" valueReference="3" causality="output" variability="continuous" initial="calculated" description="angular rate (rad/s)"><Real/></ScalarVariable>
    <!-- 5..9: the force u and the disturbance w, one per state derivative -->
    <ScalarVariable name="F" valueReference="4" causality="input" variability="continuous" description="force on the cart, +y direction (N)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="w_y" valueReference="5" causality="input" variability="continuous" description="disturbance added to y' (m/s)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="w_ydot" valueReference="6" causality="input" variability="continuous" description="disturbance added to y'' (m/s2)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="w_phi" valueReference="7" causality="input" variability="continuous" description="disturbance added to phi' (rad/s)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="w_phidot" valueReference="8" causality="input" variability="continuous" description="disturbance added to phi'' (rad/s2)"><Real start="0"/></ScalarVariable>
    <!-- 10..15: the constants of Appendix A -->
    <ScalarVariable name="m1" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="pendulum mass (kg)"><Real start="0.2"/></ScalarVariable>
    <ScalarVariable name="m2" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="cart mass (kg)"><Real start="0.5"/></ScalarVariable>
    <ScalarVariable name="nu" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="cart damping (N/m/s)"><Real start="0.1"/></ScalarVariable>
    <ScalarVariable name="l" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="pendulum length to the centre of mass (m)"><Real start="0.3"/></ScalarVariable>
    <ScalarVariable name="I" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="pendulum moment of inertia (kg m2)"><Real start="0.006"/></ScalarVariable>
    <ScalarVariable name="g0" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration (m/s2)"><Real start="9.8"/></ScalarVariable>
    <!-- 16..19: the initial state -->
    <ScalarVariable name="y_start" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="y(0) (m)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="ydot_start" valueReference="16" causality="parameter" variability="fixed" initial="exact" description="y'(0) (m/s)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="phi_start" valueReference="17" causality="parameter" variability="fixed" initial="exact" description="phi(0) (rad)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="phidot_start" valueReference="18" causality="parameter" variability="fixed" initial="exact" description="phi'(0) (rad/s)"><Real start="0"/></ScalarVariable>
    <!-- 20: the integrator -->
    <ScalarVariable name="max_step" valueReference="19" causality="parameter" variability="fixed" initial="exact" description="longest RK4 sub-step inside doStep (s)"><Real start="0.001"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
      <Unknown index="3"/>
      <Unknown index="4"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
