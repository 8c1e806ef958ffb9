<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription
  fmiVersion="2.0"
  modelName="maglev"
  guid="{0f8e2d6a-3b47-4c19-a5d2-9e61c7b3f285}"
  description="Magnetic levitation of a ball under an electromagnet, fixed-step RK4"
  generationTool="ncs"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <CoSimulation
    modelIdentifier="maglev"
    canHandleVariableCommunicationStepSize="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="false"
    canGetAndSetFMUstate="false"
    canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>

  <DefaultExperiment startTime="0" stopTime="2" stepSize="0.002"/>

  <ModelVariables>
    <ScalarVariable name="gap" valueReference="0" causality="output" variability="continuous" initial="calculated" description="distance from the magnet down to the ball (m)"><Real/></ScalarVariable>
    <ScalarVariable name="speed" valueReference="1" causality="output" variability="continuous" initial="calculated" description="downward speed of the ball (m/s)"><Real/></ScalarVariable>
    <ScalarVariable name="current" valueReference="2" causality="input" variability="continuous" description="coil current (A)"><Real start="1"/></ScalarVariable>
    <ScalarVariable name="d_gap" valueReference="3" causality="input" variability="continuous" description="disturbance added to gap' (m/s)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="d_speed" valueReference="4" causality="input" variability="continuous" description="disturbance added to speed' (m/s2)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="mass" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="ball mass (kg)"><Real start="0.05"/></ScalarVariable>
    <ScalarVariable name="k_mag" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="magnet constant (N m2/A2)"><Real start="0.00122625"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="gravitational acceleration (m/s2)"><Real start="9.81"/></ScalarVariable>
    <ScalarVariable name="gap_min" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="the ball touches the magnet at this gap (m)"><Real start="0.002"/></ScalarVariable>
    <ScalarVariable name="gap_start" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="gap(0) (m)"><Real start="0.05"/></ScalarVariable>
    <ScalarVariable name="speed_start" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="speed(0) (m/s)"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="max_step" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="longest RK4 sub-step inside doStep (s)"><Real start="0.0005"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="2"/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="1"/>
      <Unknown index="2"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
