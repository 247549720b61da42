<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="SpmsmPlant" guid="{6b5662ef-5a09-c961-3277-460936b5973e}" description="Surface-mounted PMSM with mechanics in the alpha-beta frame (amplitude-invariant Clarke), zero-order-hold voltages or a switched PWM inverter with blanking time, current sensors with offset, noise and quantisation; exponential (exact-electrical) or RK4 integration" author="ifsmo-fmu developers" version="0.1.0" license="MIT" generationTool="ifsmo-fmu 0.1.0" variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="SpmsmPlant" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="A">
      <BaseUnit A="1"/>
    </Unit>
    <Unit name="V">
      <BaseUnit kg="1" m="2" s="-3" A="-1"/>
    </Unit>
    <Unit name="Ohm">
      <BaseUnit kg="1" m="2" s="-3" A="-2"/>
    </Unit>
    <Unit name="H">
      <BaseUnit kg="1" m="2" s="-2" A="-2"/>
      <DisplayUnit name="mH" factor="1000.0"/>
    </Unit>
    <Unit name="Wb">
      <BaseUnit kg="1" m="2" s="-2" A="-1"/>
    </Unit>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="rad/s">
      <BaseUnit s="-1" rad="1"/>
      <DisplayUnit name="rpm" factor="9.54929658551372"/>
    </Unit>
    <Unit name="s">
      <BaseUnit s="1"/>
      <DisplayUnit name="us" factor="1000000.0"/>
    </Unit>
    <Unit name="N.m">
      <BaseUnit kg="1" m="2" s="-2"/>
    </Unit>
    <Unit name="kg.m2">
      <BaseUnit kg="1" m="2"/>
    </Unit>
    <Unit name="N.m.s/rad">
      <BaseUnit kg="1" m="2" s="-1" rad="-1"/>
    </Unit>
    <Unit name="Hz">
      <BaseUnit s="-1"/>
      <DisplayUnit name="kHz" factor="0.001"/>
    </Unit>
    <Unit name="1">
      <BaseUnit/>
    </Unit>
  </UnitDefinitions>
  <TypeDefinitions>
    <SimpleType name="IntegrationMethod" description="integration method of an internal sub-step">
      <Enumeration>
        <Item name="rk4" value="1" description="classical fourth-order Runge-Kutta on currents, angle and speed"/>
        <Item name="exponential" value="2" description="exact electrical solution at a frozen (predicted mean) speed, third-order mechanical coupling"/>
        <Item name="extrapolated" value="3" description="an exponential step of the sub-step and two of its halves, Richardson-extrapolated: fourth order"/>
        <Item name="coupled" value="4" description="the exponential step with the speed change within it coupled to second order: fourth order at one step&apos;s cost, one sub-step per 100 us controller sample"/>
      </Enumeration>
    </SimpleType>
    <SimpleType name="InverterModel" description="how the inverter is modelled">
      <Enumeration>
        <Item name="averaged" value="1" description="the phase voltages u_a, u_b, u_c are applied as given (the PWM-period average)"/>
        <Item name="switched" value="2" description="the duty cycles duty_a..c on a centre-aligned carrier at inverter.f_pwm switch the legs between the DC rails; blanking time and device drop; exact integration between switching instants"/>
        <Item name="textbook" value="3" description="the textbook average with blanking: each leg applies duty*u_dc - sgn(i)*u_dc*inverter.dead_time*inverter.f_pwm over the step, the sign that of the phase current at the step&apos;s start (no ripple, no device drop)"/>
      </Enumeration>
    </SimpleType>
  </TypeDefinitions>
  <LogCategories>
    <Category name="logEvents" description="FMI calls and events"/>
    <Category name="logStatusWarning" description="warnings"/>
    <Category name="logStatusError" description="errors"/>
    <Category name="logStatusFatal" description="fatal errors"/>
    <Category name="logAll" description="everything"/>
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="0.1" stepSize="1e-6"/>
  <ModelVariables>
    <!-- index 1 -->
    <ScalarVariable name="u_a" valueReference="1" description="phase voltage a (to star point), held over the step" causality="input" variability="continuous">
      <Real unit="V" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 2 -->
    <ScalarVariable name="u_b" valueReference="2" description="phase voltage b (to star point), held over the step" causality="input" variability="continuous">
      <Real unit="V" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 3 -->
    <ScalarVariable name="u_c" valueReference="3" description="phase voltage c (to star point), held over the step" causality="input" variability="continuous">
      <Real unit="V" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 4 -->
    <ScalarVariable name="load_torque" valueReference="4" description="load torque T_L opposing positive rotation" causality="input" variability="continuous">
      <Real unit="N.m" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 5 -->
    <ScalarVariable name="duty_a" valueReference="5" description="gate duty cycle of leg a (switched inverter; latched at each carrier period start)" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 6 -->
    <ScalarVariable name="duty_b" valueReference="6" description="gate duty cycle of leg b (switched inverter; latched at each carrier period start)" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 7 -->
    <ScalarVariable name="duty_c" valueReference="7" description="gate duty cycle of leg c (switched inverter; latched at each carrier period start)" causality="input" variability="continuous">
      <Real unit="1" min="0.0" max="1.0" start="0.5"/>
    </ScalarVariable>
    <!-- index 8 -->
    <ScalarVariable name="pwm_enable" valueReference="8" description="gates enabled (every inverter model); false opens all six switches: the commands are ignored and the phase currents flow only through the free-wheeling diodes into the DC link (none while the line-to-line back-EMF stays below inverter.u_dc + 2*inverter.v_drop, six-pulse rectification with its braking torque above it); the rotor coasts otherwise" causality="input" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
    <!-- index 9 -->
    <ScalarVariable name="i_a" valueReference="20" description="measured phase current a: (1 + sensor.gain_a) * true + sensor.offset + sensor.offset_a + noise, quantised to sensor.lsb; sampled at the carrier peak (switched) or the step end (averaged)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 10 -->
    <ScalarVariable name="i_b" valueReference="21" description="measured phase current b (as i_a)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 11 -->
    <ScalarVariable name="i_c" valueReference="22" description="measured phase current c (as i_a)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 12 -->
    <ScalarVariable name="theta_e" valueReference="23" description="electrical rotor angle (d axis from alpha), wrapped to [0, 2pi)" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <!-- index 13 -->
    <ScalarVariable name="omega_m" valueReference="24" description="mechanical rotor speed" causality="output" variability="continuous" initial="calculated">
      <Real unit="rad/s" displayUnit="rpm"/>
    </ScalarVariable>
    <!-- index 14 -->
    <ScalarVariable name="torque" valueReference="25" description="electromagnetic torque 1.5*p*(psi_f*i_q + (L_d - L_q)*i_d*i_q)" causality="output" variability="continuous" initial="calculated">
      <Real unit="N.m"/>
    </ScalarVariable>
    <!-- index 15 -->
    <ScalarVariable name="i_a_true" valueReference="26" description="true phase current a at the end of the step (unmeasured, for metrics)" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 16 -->
    <ScalarVariable name="i_b_true" valueReference="27" description="true phase current b at the end of the step" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 17 -->
    <ScalarVariable name="i_c_true" valueReference="28" description="true phase current c at the end of the step" causality="output" variability="continuous" initial="calculated">
      <Real unit="A"/>
    </ScalarVariable>
    <!-- index 18 -->
    <ScalarVariable name="R_s" valueReference="100" description="stator resistance" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Ohm" min="0.0" max="1000.0" start="0.205"/>
    </ScalarVariable>
    <!-- index 19 -->
    <ScalarVariable name="L_s" valueReference="101" description="stator inductance: sets L_d = L_q (surface magnets) where L_d or L_q is 0" causality="parameter" variability="tunable" initial="exact">
      <Real unit="H" min="1e-9" max="10.0" start="0.0001"/>
    </ScalarVariable>
    <!-- index 20 -->
    <ScalarVariable name="psi_f" valueReference="102" description="permanent-magnet flux linkage" causality="parameter" variability="tunable" initial="exact">
      <Real unit="Wb" min="0.0" max="100.0" start="0.25"/>
    </ScalarVariable>
    <!-- index 21 -->
    <ScalarVariable name="pole_pairs" valueReference="103" description="pole pairs" causality="parameter" variability="fixed" initial="exact">
      <Integer min="1" max="100" start="4"/>
    </ScalarVariable>
    <!-- index 22 -->
    <ScalarVariable name="J" valueReference="104" description="rotor and load inertia" causality="parameter" variability="tunable" initial="exact">
      <Real unit="kg.m2" min="1e-12" max="1000000.0" start="0.0015"/>
    </ScalarVariable>
    <!-- index 23 -->
    <ScalarVariable name="B" valueReference="105" description="viscous friction coefficient" causality="parameter" variability="tunable" initial="exact">
      <Real unit="N.m.s/rad" min="0.0" max="1000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 24 -->
    <ScalarVariable name="theta0" valueReference="106" description="initial electrical angle" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad" displayUnit="deg" min="-1000.0" max="1000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 25 -->
    <ScalarVariable name="omega0" valueReference="107" description="initial mechanical speed" causality="parameter" variability="fixed" initial="exact">
      <Real unit="rad/s" displayUnit="rpm" min="-100000.0" max="100000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 26 -->
    <ScalarVariable name="integration_step" valueReference="108" description="longest internal sub-step: each communication step is split into the fewest equal sub-steps no longer than this, each integrated by integration_method (rk4: error fourth order in it; exponential: currents exact at constant speed, error third order in it through the speed change)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" displayUnit="us" min="1e-9" max="0.001" start="1e-6"/>
    </ScalarVariable>
    <!-- index 27 -->
    <ScalarVariable name="integration_method" valueReference="109" description="integration method of a sub-step: rk4, exponential (exact stator solution with the speed frozen at its predicted mean over the sub-step), extrapolated (exponential over the sub-step and over its two halves, Richardson-extrapolated) or coupled (exponential with the speed change within the sub-step to second order)" causality="parameter" variability="tunable" initial="exact">
      <Enumeration declaredType="IntegrationMethod" start="2"/>
    </ScalarVariable>
    <!-- index 28 -->
    <ScalarVariable name="inverter.model" valueReference="110" description="averaged: u_a, u_b, u_c applied as given; switched: duty_a..c on a centre-aligned carrier, switch states integrated exactly between switching instants" causality="parameter" variability="fixed" initial="exact">
      <Enumeration declaredType="InverterModel" start="1"/>
    </ScalarVariable>
    <!-- index 29 -->
    <ScalarVariable name="inverter.u_dc" valueReference="111" description="DC-link voltage of the switched inverter" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" min="0.0" max="100000.0" start="300.0"/>
    </ScalarVariable>
    <!-- index 30 -->
    <ScalarVariable name="inverter.f_pwm" valueReference="112" description="carrier frequency of the switched inverter; its period should equal the controller&apos;s sample time and the communication step" causality="parameter" variability="fixed" initial="exact">
      <Real unit="Hz" displayUnit="kHz" min="1.0" max="10000000.0" start="10000.0"/>
    </ScalarVariable>
    <!-- index 31 -->
    <ScalarVariable name="inverter.dead_time" valueReference="113" description="blanking time after every gate edge (both switches off, the leg voltage set by the sign of the phase current); must be shorter than half the carrier period" causality="parameter" variability="tunable" initial="exact">
      <Real unit="s" displayUnit="us" min="0.0" max="0.5" start="0.0"/>
    </ScalarVariable>
    <!-- index 32 -->
    <ScalarVariable name="inverter.v_drop" valueReference="114" description="forward drop of a conducting switch or diode: the leg voltage loses v_drop*sgn(i)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="V" min="0.0" max="1000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 33 -->
    <ScalarVariable name="sensor.noise_rms" valueReference="115" description="RMS of the Gaussian noise added to each measured phase current (independent per phase and sample)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 34 -->
    <ScalarVariable name="sensor.lsb" valueReference="116" description="quantisation step of the measured currents (round to the nearest multiple); 0 = none" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="0.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 35 -->
    <ScalarVariable name="sensor.offset" valueReference="117" description="offset added to each measured phase current, the same on all three (a common-mode error the controller&apos;s Clarke transform cancels; sensor.offset_a..c are per phase)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 36 -->
    <ScalarVariable name="sensor.seed" valueReference="118" description="seed of the sensor-noise generator (xoshiro256++ seeded by splitmix64): the same seed gives the same run bit for bit" causality="parameter" variability="fixed" initial="exact">
      <Integer start="0"/>
    </ScalarVariable>
    <!-- index 37 -->
    <ScalarVariable name="sensor.offset_a" valueReference="119" description="offset of phase a&apos;s current sensor, added to sensor.offset (a shunt amplifier&apos;s input offset: different on each phase)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 38 -->
    <ScalarVariable name="sensor.offset_b" valueReference="120" description="offset of phase b&apos;s current sensor, added to sensor.offset (a shunt amplifier&apos;s input offset: different on each phase)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 39 -->
    <ScalarVariable name="sensor.offset_c" valueReference="121" description="offset of phase c&apos;s current sensor, added to sensor.offset (a shunt amplifier&apos;s input offset: different on each phase)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="A" min="-1000000.0" max="1000000.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 40 -->
    <ScalarVariable name="sensor.gain_a" valueReference="122" description="relative gain error of phase a&apos;s current sensor: it reads (1 + sensor.gain_a) times the current (0.01 = 1 % high)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="-0.5" max="0.5" start="0.0"/>
    </ScalarVariable>
    <!-- index 41 -->
    <ScalarVariable name="sensor.gain_b" valueReference="123" description="relative gain error of phase b&apos;s current sensor: it reads (1 + sensor.gain_b) times the current (0.01 = 1 % high)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="-0.5" max="0.5" start="0.0"/>
    </ScalarVariable>
    <!-- index 42 -->
    <ScalarVariable name="sensor.gain_c" valueReference="124" description="relative gain error of phase c&apos;s current sensor: it reads (1 + sensor.gain_c) times the current (0.01 = 1 % high)" causality="parameter" variability="tunable" initial="exact">
      <Real unit="1" min="-0.5" max="0.5" start="0.0"/>
    </ScalarVariable>
    <!-- index 43 -->
    <ScalarVariable name="L_d" valueReference="125" description="d-axis inductance (interior magnets); 0: L_s. Given (&gt; 0), it wins over L_s" causality="parameter" variability="tunable" initial="exact">
      <Real unit="H" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
    <!-- index 44 -->
    <ScalarVariable name="L_q" valueReference="126" description="q-axis inductance (interior magnets); 0: L_s. Given (&gt; 0), it wins over L_s" causality="parameter" variability="tunable" initial="exact">
      <Real unit="H" min="0.0" max="10.0" start="0.0"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="9" dependencies=""/>
      <Unknown index="10" dependencies=""/>
      <Unknown index="11" dependencies=""/>
      <Unknown index="12" dependencies=""/>
      <Unknown index="13" dependencies=""/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
    </Outputs>
    <InitialUnknowns>
      <Unknown index="9" dependencies="33 34 35 36 37 38 39 40 41 42"/>
      <Unknown index="10" dependencies="33 34 35 36 37 38 39 40 41 42"/>
      <Unknown index="11" dependencies="33 34 35 36 37 38 39 40 41 42"/>
      <Unknown index="12" dependencies="24"/>
      <Unknown index="13" dependencies="25"/>
      <Unknown index="14" dependencies=""/>
      <Unknown index="15" dependencies=""/>
      <Unknown index="16" dependencies=""/>
      <Unknown index="17" dependencies=""/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
