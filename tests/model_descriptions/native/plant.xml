<fmiModelDescription author="quadcosim developers" description="Linear near-hover quadrotor, eqs. (1)-(6) and (18) of the report" fmiVersion="2.0" license="MIT" modelName="Plant" numberOfEventIndicators="0" variableNamingConvention="structured" version="0.1.0">
  <ModelExchange canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true" modelIdentifier="Plant" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="plant.c" />
    </SourceFiles>
  </ModelExchange>
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Plant" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="plant.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2" />
    </Unit>
    <Unit name="N.m/s">
      <BaseUnit kg="1" m="2" s="-3" />
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1" />
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2" />
    </Unit>
    <Unit name="m">
      <BaseUnit m="1" />
    </Unit>
    <Unit name="m/s">
      <BaseUnit m="1" s="-1" />
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2" />
    </Unit>
    <Unit name="m2">
      <BaseUnit m="2" />
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1" />
    </Unit>
    <Unit name="rad/s">
      <BaseUnit rad="1" s="-1" />
    </Unit>
    <Unit name="rad/s2">
      <BaseUnit rad="1" s="-2" />
    </Unit>
    <Unit name="rad2">
      <BaseUnit rad="2" />
    </Unit>
    <Unit name="s">
      <BaseUnit s="1" />
    </Unit>
  </UnitDefinitions>
  <LogCategories>
    <Category description="Log messages with fmi2Warning status." name="logStatusWarning" />
    <Category description="Log messages with fmi2Discard status." name="logStatusDiscard" />
    <Category description="Log messages with fmi2Error status." name="logStatusError" />
    <Category description="Log messages with fmi2Fatal status." name="logStatusFatal" />
    <Category description="Log all messages." name="logAll" />
  </LogCategories>
  <DefaultExperiment startTime="0.0" stepSize="0.001" stopTime="20.0" />
  <ModelVariables>
    <ScalarVariable causality="parameter" description="Vehicle mass m (must be &gt; 0)" name="m" valueReference="0" variability="fixed">
      <Real min="0" start="2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Moment of inertia about the body x axis (must be &gt; 0)" name="Ix" valueReference="1" variability="fixed">
      <Real min="0" start="0.5" unit="kg.m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Moment of inertia about the body y axis (must be &gt; 0)" name="Iy" valueReference="2" variability="fixed">
      <Real min="0" start="0.5" unit="kg.m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Moment of inertia about the body z axis (must be &gt; 0)" name="Iz" valueReference="3" variability="fixed">
      <Real min="0" start="0.9" unit="kg.m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Time constant T1 of the torque lag, eq. (5) (must be &gt; 0)" name="T1" valueReference="4" variability="fixed">
      <Real min="0" start="0.001" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Time constant T2 of the onboard rate loop, eq. (4) (must be &gt; 0)" name="T2" valueReference="5" variability="fixed">
      <Real min="0" start="0.001" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Gravitational acceleration g (must be &gt; 0)" name="g" valueReference="6" variability="fixed">
      <Real min="0" start="9.81" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Variance of the Gaussian measurement noise on each position channel, x, y and z (0: none)" name="noise_variance_position" valueReference="7" variability="fixed">
      <Real min="0" start="0.001" unit="m2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Variance of the Gaussian measurement noise on each attitude channel, phi, theta and psi (0: none)" name="noise_variance_attitude" valueReference="8" variability="fixed">
      <Real min="0" start="0.001" unit="rad2" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Period at which a new noise sample is drawn (must be &gt; 0)" name="noise_sample_time" valueReference="9" variability="fixed">
      <Real min="0" start="0.001" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Seed of the measurement noise generator" name="seed" valueReference="10" variability="fixed">
      <Integer min="0" start="0" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state x" name="x0" valueReference="11" variability="fixed">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state y" name="y0" valueReference="12" variability="fixed">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state z" name="z0" valueReference="13" variability="fixed">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state vx" name="vx0" valueReference="14" variability="fixed">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state vy" name="vy0" valueReference="15" variability="fixed">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state vz" name="vz0" valueReference="16" variability="fixed">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state phi" name="phi0" valueReference="17" variability="fixed">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state theta" name="theta0" valueReference="18" variability="fixed">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state psi" name="psi0" valueReference="19" variability="fixed">
      <Real start="0" unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state p" name="p0" valueReference="20" variability="fixed">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state q" name="q0" valueReference="21" variability="fixed">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state r" name="r0" valueReference="22" variability="fixed">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state tau_phi" name="tau_phi0" valueReference="23" variability="fixed">
      <Real start="0" unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state tau_theta" name="tau_theta0" valueReference="24" variability="fixed">
      <Real start="0" unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial value of the state tau_psi" name="tau_psi0" valueReference="25" variability="fixed">
      <Real start="0" unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Collective thrust deviation T = T~ - m g; m z'' = -T, eq. (7)" name="T" valueReference="26" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded roll rate" name="p_cmd" valueReference="27" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded pitch rate" name="q_cmd" valueReference="28" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Commanded yaw rate" name="r_cmd" valueReference="29" variability="continuous">
      <Real start="0" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="External force along x (the human's push)" name="Fx" valueReference="30" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="External force along y" name="Fy" valueReference="31" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="External force along z" name="Fz" valueReference="32" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state x" name="x" valueReference="33" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state y" name="y" valueReference="34" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state z" name="z" valueReference="35" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state vx" name="vx" valueReference="36" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state vy" name="vy" valueReference="37" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state vz" name="vz" valueReference="38" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state phi" name="phi" valueReference="39" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state theta" name="theta" valueReference="40" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state psi" name="psi" valueReference="41" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state p" name="p" valueReference="42" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state q" name="q" valueReference="43" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state r" name="r" valueReference="44" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state tau_phi" name="tau_phi" valueReference="45" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state tau_theta" name="tau_theta" valueReference="46" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="True state tau_psi" name="tau_psi" valueReference="47" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Measured x, y = C xi + v" name="meas_x" valueReference="48" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Measured y, y = C xi + v" name="meas_y" valueReference="49" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Measured z, y = C xi + v" name="meas_z" valueReference="50" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Measured phi, y = C xi + v" name="meas_phi" valueReference="51" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Measured theta, y = C xi + v" name="meas_theta" valueReference="52" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Measured psi, y = C xi + v" name="meas_psi" valueReference="53" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 0, which holds the value of output x" name="state.x" valueReference="54" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 1, which holds the value of output y" name="state.y" valueReference="55" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 2, which holds the value of output z" name="state.z" valueReference="56" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 3, which holds the value of output vx" name="state.vx" valueReference="57" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 4, which holds the value of output vy" name="state.vy" valueReference="58" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 5, which holds the value of output vz" name="state.vz" valueReference="59" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 6, which holds the value of output phi" name="state.phi" valueReference="60" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 7, which holds the value of output theta" name="state.theta" valueReference="61" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 8, which holds the value of output psi" name="state.psi" valueReference="62" variability="continuous">
      <Real unit="rad" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 9, which holds the value of output p" name="state.p" valueReference="63" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 10, which holds the value of output q" name="state.q" valueReference="64" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 11, which holds the value of output r" name="state.r" valueReference="65" variability="continuous">
      <Real unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 12, which holds the value of output tau_phi" name="state.tau_phi" valueReference="66" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 13, which holds the value of output tau_theta" name="state.tau_theta" valueReference="67" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 14, which holds the value of output tau_psi" name="state.tau_psi" valueReference="68" variability="continuous">
      <Real unit="N.m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.x" name="der(state.x)" valueReference="69" variability="continuous">
      <Real derivative="55" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.y" name="der(state.y)" valueReference="70" variability="continuous">
      <Real derivative="56" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.z" name="der(state.z)" valueReference="71" variability="continuous">
      <Real derivative="57" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vx" name="der(state.vx)" valueReference="72" variability="continuous">
      <Real derivative="58" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vy" name="der(state.vy)" valueReference="73" variability="continuous">
      <Real derivative="59" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vz" name="der(state.vz)" valueReference="74" variability="continuous">
      <Real derivative="60" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.phi" name="der(state.phi)" valueReference="75" variability="continuous">
      <Real derivative="61" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.theta" name="der(state.theta)" valueReference="76" variability="continuous">
      <Real derivative="62" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.psi" name="der(state.psi)" valueReference="77" variability="continuous">
      <Real derivative="63" unit="rad/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.p" name="der(state.p)" valueReference="78" variability="continuous">
      <Real derivative="64" unit="rad/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.q" name="der(state.q)" valueReference="79" variability="continuous">
      <Real derivative="65" unit="rad/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.r" name="der(state.r)" valueReference="80" variability="continuous">
      <Real derivative="66" unit="rad/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.tau_phi" name="der(state.tau_phi)" valueReference="81" variability="continuous">
      <Real derivative="67" unit="N.m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.tau_theta" name="der(state.tau_theta)" valueReference="82" variability="continuous">
      <Real derivative="68" unit="N.m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.tau_psi" name="der(state.tau_psi)" valueReference="83" variability="continuous">
      <Real derivative="69" unit="N.m/s" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown dependencies="" index="34" />
      <Unknown dependencies="" index="35" />
      <Unknown dependencies="" index="36" />
      <Unknown dependencies="" index="37" />
      <Unknown dependencies="" index="38" />
      <Unknown dependencies="" index="39" />
      <Unknown dependencies="" index="40" />
      <Unknown dependencies="" index="41" />
      <Unknown dependencies="" index="42" />
      <Unknown dependencies="" index="43" />
      <Unknown dependencies="" index="44" />
      <Unknown dependencies="" index="45" />
      <Unknown dependencies="" index="46" />
      <Unknown dependencies="" index="47" />
      <Unknown dependencies="" index="48" />
      <Unknown dependencies="" index="49" />
      <Unknown dependencies="" index="50" />
      <Unknown dependencies="" index="51" />
      <Unknown dependencies="" index="52" />
      <Unknown dependencies="" index="53" />
      <Unknown dependencies="" index="54" />
    </Outputs>
    <Derivatives>
      <Unknown index="70" />
      <Unknown index="71" />
      <Unknown index="72" />
      <Unknown index="73" />
      <Unknown index="74" />
      <Unknown index="75" />
      <Unknown index="76" />
      <Unknown index="77" />
      <Unknown index="78" />
      <Unknown index="79" />
      <Unknown index="80" />
      <Unknown index="81" />
      <Unknown index="82" />
      <Unknown index="83" />
      <Unknown index="84" />
    </Derivatives>
    <InitialUnknowns>
      <Unknown dependencies="12" index="34" />
      <Unknown dependencies="13" index="35" />
      <Unknown dependencies="14" index="36" />
      <Unknown dependencies="15" index="37" />
      <Unknown dependencies="16" index="38" />
      <Unknown dependencies="17" index="39" />
      <Unknown dependencies="18" index="40" />
      <Unknown dependencies="19" index="41" />
      <Unknown dependencies="20" index="42" />
      <Unknown dependencies="21" index="43" />
      <Unknown dependencies="22" index="44" />
      <Unknown dependencies="23" index="45" />
      <Unknown dependencies="24" index="46" />
      <Unknown dependencies="25" index="47" />
      <Unknown dependencies="26" index="48" />
      <Unknown dependencies="8 9 10 11 12" index="49" />
      <Unknown dependencies="8 9 10 11 13" index="50" />
      <Unknown dependencies="8 9 10 11 14" index="51" />
      <Unknown dependencies="8 9 10 11 18" index="52" />
      <Unknown dependencies="8 9 10 11 19" index="53" />
      <Unknown dependencies="8 9 10 11 20" index="54" />
      <Unknown dependencies="12" index="55" />
      <Unknown dependencies="13" index="56" />
      <Unknown dependencies="14" index="57" />
      <Unknown dependencies="15" index="58" />
      <Unknown dependencies="16" index="59" />
      <Unknown dependencies="17" index="60" />
      <Unknown dependencies="18" index="61" />
      <Unknown dependencies="19" index="62" />
      <Unknown dependencies="20" index="63" />
      <Unknown dependencies="21" index="64" />
      <Unknown dependencies="22" index="65" />
      <Unknown dependencies="23" index="66" />
      <Unknown dependencies="24" index="67" />
      <Unknown dependencies="25" index="68" />
      <Unknown dependencies="26" index="69" />
      <Unknown index="70" />
      <Unknown index="71" />
      <Unknown index="72" />
      <Unknown index="73" />
      <Unknown index="74" />
      <Unknown index="75" />
      <Unknown index="76" />
      <Unknown index="77" />
      <Unknown index="78" />
      <Unknown index="79" />
      <Unknown index="80" />
      <Unknown index="81" />
      <Unknown index="82" />
      <Unknown index="83" />
      <Unknown index="84" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
