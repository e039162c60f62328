<fmiModelDescription author="quadcosim developers" description="Admittance controller, eqs. (15), (16) and (25)-(28) of the report" fmiVersion="2.0" license="MIT" modelName="Admittance" numberOfEventIndicators="3" variableNamingConvention="structured" version="0.1.0">
  <ModelExchange canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" completedIntegratorStepNotNeeded="true" modelIdentifier="Admittance" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="admittance.c" />
    </SourceFiles>
  </ModelExchange>
  <CoSimulation canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="true" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canNotUseMemoryManagementFunctions="true" canSerializeFMUstate="true" modelIdentifier="Admittance" needsExecutionTool="false" providesDirectionalDerivative="true">
    <SourceFiles>
      <File name="runtime.c" />
      <File name="linalg.c" />
      <File name="fmi2.c" />
      <File name="admittance.c" />
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
    <Unit name="N">
      <BaseUnit kg="1" m="1" s="-2" />
    </Unit>
    <Unit name="N.s/m">
      <BaseUnit kg="1" s="-1" />
    </Unit>
    <Unit name="N/m">
      <BaseUnit kg="1" s="-2" />
    </Unit>
    <Unit name="kg">
      <BaseUnit kg="1" />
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
    <ScalarVariable causality="parameter" description="Apparent inertia along x (must be &gt; 0)" name="Mx" valueReference="0" variability="fixed">
      <Real min="0" start="2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Apparent inertia along y (must be &gt; 0)" name="My" valueReference="1" variability="fixed">
      <Real min="0" start="2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Apparent inertia along z (must be &gt; 0)" name="Mz" valueReference="2" variability="fixed">
      <Real min="0" start="2" unit="kg" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired damping along x" name="Dx" valueReference="3" variability="fixed">
      <Real min="0" start="0.9" unit="N.s/m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired damping along y" name="Dy" valueReference="4" variability="fixed">
      <Real min="0" start="0.9" unit="N.s/m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired damping along z" name="Dz" valueReference="5" variability="fixed">
      <Real min="0" start="0.9" unit="N.s/m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired stiffness along x (0: no return)" name="Kx" valueReference="6" variability="fixed">
      <Real min="0" start="0.9" unit="N/m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired stiffness along y (0: no return)" name="Ky" valueReference="7" variability="fixed">
      <Real min="0" start="0.9" unit="N/m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Desired stiffness along z (0: no return)" name="Kz" valueReference="8" variability="fixed">
      <Real min="0" start="0.9" unit="N/m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Force threshold of the switch" name="threshold" valueReference="9" variability="tunable">
      <Real min="0" start="0.3" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Switch rule: 0 per axis F_i &gt; threshold (authors' code); 1 per axis |F_i| &gt; threshold; 2 norm above threshold for longer than dwell (ECC 2013), same rule to switch off" name="switch_mode" valueReference="10" variability="fixed">
      <Integer max="2" min="0" start="0" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Dwell time of switch rule 2" name="dwell" valueReference="11" variability="tunable">
      <Real min="0" start="0.3" unit="s" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Pass the desired trajectory straight through (Figs. 3, 4)" name="bypass" valueReference="12" variability="fixed">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Eq. (15) with the desired velocity and acceleration, starting on X_d; off: eq. (16) with Xd' = Xd'' = 0, as the authors ran it" name="track_desired_motion" valueReference="13" variability="fixed">
      <Boolean start="false" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial reference x_r(t0) without track_desired_motion: the vehicle's initial position" name="xr0" valueReference="14" variability="fixed">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial reference y_r(t0) without track_desired_motion: the vehicle's initial position" name="yr0" valueReference="15" variability="fixed">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="parameter" description="Initial reference z_r(t0) without track_desired_motion: the vehicle's initial position" name="zr0" valueReference="16" variability="fixed">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory x" name="xd" valueReference="17" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory y" name="yd" valueReference="18" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory z" name="zd" valueReference="19" variability="continuous">
      <Real start="0" unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory vx" name="vxd" valueReference="20" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory vy" name="vyd" valueReference="21" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory vz" name="vzd" valueReference="22" variability="continuous">
      <Real start="0" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory ax" name="axd" valueReference="23" variability="continuous">
      <Real start="0" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory ay" name="ayd" valueReference="24" variability="continuous">
      <Real start="0" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Desired trajectory az" name="azd" valueReference="25" variability="continuous">
      <Real start="0" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated external force Fx" name="Fx" valueReference="26" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated external force Fy" name="Fy" valueReference="27" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="input" description="Estimated external force Fz" name="Fz" valueReference="28" variability="continuous">
      <Real start="0" unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference x" name="xr" valueReference="29" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference y" name="yr" valueReference="30" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference z" name="zr" valueReference="31" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference vx" name="vxr" valueReference="32" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference vy" name="vyr" valueReference="33" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference vz" name="vzr" valueReference="34" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference ax" name="axr" valueReference="35" variability="continuous">
      <Real unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference ay" name="ayr" valueReference="36" variability="continuous">
      <Real unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Modified reference az" name="azr" valueReference="37" variability="continuous">
      <Real unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Force Fx after the switch, seen by the admittance" name="Fx_applied" valueReference="38" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Force Fy after the switch, seen by the admittance" name="Fy_applied" valueReference="39" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="output" description="Force Fz after the switch, seen by the admittance" name="Fz_applied" valueReference="40" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 0, which holds the value of output xr" name="state.xr" valueReference="41" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 1, which holds the value of output yr" name="state.yr" valueReference="42" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 2, which holds the value of output zr" name="state.zr" valueReference="43" variability="continuous">
      <Real unit="m" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 3, which holds the value of output vxr" name="state.vxr" valueReference="44" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 4, which holds the value of output vyr" name="state.vyr" valueReference="45" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Continuous state 5, which holds the value of output vzr" name="state.vzr" valueReference="46" variability="continuous">
      <Real unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.xr" name="der(state.xr)" valueReference="47" variability="continuous">
      <Real derivative="42" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.yr" name="der(state.yr)" valueReference="48" variability="continuous">
      <Real derivative="43" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.zr" name="der(state.zr)" valueReference="49" variability="continuous">
      <Real derivative="44" unit="m/s" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vxr" name="der(state.vxr)" valueReference="50" variability="continuous">
      <Real derivative="45" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vyr" name="der(state.vyr)" valueReference="51" variability="continuous">
      <Real derivative="46" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Time derivative of state.vzr" name="der(state.vzr)" valueReference="52" variability="continuous">
      <Real derivative="47" unit="m/s2" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Crosses 0 where the switch of axis x turns: F^x - threshold (switch_mode 0), |F^x| - threshold (1); |F^| - threshold on axis x (2); else 1" name="switch.x" valueReference="53" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Crosses 0 where the switch of axis y turns: F^y - threshold (switch_mode 0), |F^y| - threshold (1); |F^| - threshold on axis x (2); else 1" name="switch.y" valueReference="54" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
    <ScalarVariable causality="local" description="Crosses 0 where the switch of axis z turns: F^z - threshold (switch_mode 0), |F^z| - threshold (1); |F^| - threshold on axis x (2); else 1" name="switch.z" valueReference="55" variability="continuous">
      <Real unit="N" />
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown dependencies="18" index="30" />
      <Unknown dependencies="19" index="31" />
      <Unknown dependencies="20" index="32" />
      <Unknown dependencies="21" index="33" />
      <Unknown dependencies="22" index="34" />
      <Unknown dependencies="23" index="35" />
      <Unknown dependencies="18 21 24 27" index="36" />
      <Unknown dependencies="19 22 25 28" index="37" />
      <Unknown dependencies="20 23 26 29" index="38" />
      <Unknown dependencies="27" index="39" />
      <Unknown dependencies="28" index="40" />
      <Unknown dependencies="29" index="41" />
    </Outputs>
    <Derivatives>
      <Unknown index="48" />
      <Unknown index="49" />
      <Unknown index="50" />
      <Unknown index="51" />
      <Unknown index="52" />
      <Unknown index="53" />
    </Derivatives>
    <InitialUnknowns>
      <Unknown dependencies="1 4 7 10 11 13 14 15 18" index="30" />
      <Unknown dependencies="2 5 8 10 11 13 14 16 19" index="31" />
      <Unknown dependencies="3 6 9 10 11 13 14 17 20" index="32" />
      <Unknown dependencies="1 4 7 10 11 13 14 15 21" index="33" />
      <Unknown dependencies="2 5 8 10 11 13 14 16 22" index="34" />
      <Unknown dependencies="3 6 9 10 11 13 14 17 23" index="35" />
      <Unknown dependencies="1 4 7 10 11 13 14 15 18 21 24 27" index="36" />
      <Unknown dependencies="2 5 8 10 11 13 14 16 19 22 25 28" index="37" />
      <Unknown dependencies="3 6 9 10 11 13 14 17 20 23 26 29" index="38" />
      <Unknown dependencies="10 11 13 27" index="39" />
      <Unknown dependencies="10 11 13 28" index="40" />
      <Unknown dependencies="10 11 13 29" index="41" />
      <Unknown dependencies="1 4 7 10 11 13 14 15 18" index="42" />
      <Unknown dependencies="2 5 8 10 11 13 14 16 19" index="43" />
      <Unknown dependencies="3 6 9 10 11 13 14 17 20" index="44" />
      <Unknown dependencies="1 4 7 10 11 13 14 15 21" index="45" />
      <Unknown dependencies="2 5 8 10 11 13 14 16 22" index="46" />
      <Unknown dependencies="3 6 9 10 11 13 14 17 23" index="47" />
      <Unknown index="48" />
      <Unknown index="49" />
      <Unknown index="50" />
      <Unknown index="51" />
      <Unknown index="52" />
      <Unknown index="53" />
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
