<!--
  Fujitsu HOAP-2, as MJCF (MuJoCo XML). The one robot description of this project: sim-backend's
  rapier engine loads it with rapier3d-mjcf, its MuJoCo engine (feature `mujoco`) with MuJoCo.

  Every figure is from ../shared/docs/hoap2-model.md (read from the Webots HOAP-2 model):
  joint axes, anchors and limits (§1.2), masses, centres of mass and inertias (§2.1), box
  colliders (§2.2) and the sole pads (§2.3). Units: m, kg, rad, N·m. Frames: +x forward, +y left,
  +z up; every child frame is only translated from its parent (no rotations at zero pose).

  Where the source gives no value, the sheet's suggested values are used (§6.1), and each such
  place says "SUGGESTED":
  - hip-yaw, hip-pitch, arm-link-1 and neck links: centre of mass on the joint axis (0 0 0) and
    the inertia of a solid sphere of r = 0.02 m (0.4 m r²), instead of Webots' 1 mm-cube point
    masses;
  - each foot carries its sole pad merged into one body (as Webots merges them), with the
    merged mass properties of §2.1; the pad box is the foot's contact collider.
  - the waist's inertia is the sheet's box estimate (0.04 × 0.134 × 0.08 m, 0.49768 kg:
    Ixx 1.01e-3, Iyy 3.3e-4, Izz 8.1e-4) instead of Webots' nearly degenerate one (principal
    moments 6.2e-7, 3.45e-4, 3.45e-4);
  - every joint has armature 0.005 kg·m² and damping 0.05 N·m·s/rad: a geared servo's reflected
    rotor inertia and friction, which the Webots model lacks. Measured in both engines
    (scripts/sim/model_variants.py, docs/decisions.md §33): without them MuJoCo falls within
    1.1 s at a 2 ms step and rapier within 5 s at 4 ms; with them both walk the vendor file at
    1, 2 and 4 ms.

  Contact: robot geoms have contype 1, conaffinity 0 and the floor contype 0, conaffinity 1, so
  the robot collides with the floor and never with itself (the Webots model's self-collision is
  off). On a flat floor only the sole pads touch: they reach 6 mm below the foot boxes.

  Servos: every joint is a position servo with kp 100 N·m/rad and kv 2 N·m·s/rad, its torque
  capped at the motor's 9 N·m. The motors' 5 rad/s speed limit is enforced on the commanded
  targets, by the robot server and the simulator.
-->
<mujoco model="hoap2">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>

  <default>
    <!-- SUGGESTED: a geared servo's reflected rotor inertia and friction (see the header) -->
    <joint type="hinge" damping="0.05" armature="0.005"/>
    <geom type="box" contype="1" conaffinity="0" friction="1 0.005 0.0001" rgba="0.75 0.75 0.8 1"/>
    <position kp="100" kv="2" forcerange="-9 9"/>
    <default class="sole">
      <geom rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <geom name="floor" type="plane" size="5 5 0.1" contype="0" conaffinity="1" rgba="0.5 0.6 0.5 1"/>
    <light pos="0 0 3" dir="0 0 -1"/>

    <!-- Torso: the root. At zero pose its origin stands 0.2955 m above the sole-pad bottoms. -->
    <body name="torso" pos="0 0 0.2955">
      <freejoint name="root"/>
      <inertial pos="-0.03 0.000279815 0.0671529" mass="2.37622"
                fullinertia="0.008602 0.011272 0.009781 -0.000016 0.000478 -0.000003"/>
      <geom name="chest" pos="-0.021 0 0.056" size="0.05 0.067 0.0675"/>
      <geom name="backpack" pos="-0.099 0 0.09" size="0.0315 0.067 0.0665"/>
      <geom name="lower_back" pos="-0.089 0 -0.005" size="0.0215 0.067 0.0265"/>
      <site name="imu" pos="0 0 0"/>

      <!-- Waist: the legs hang from it; body_joint_1 bends the trunk forward over the legs. -->
      <body name="waist" pos="0 0 0">
        <joint name="body_joint_1" axis="0 -1 0" range="-0.017453 1.5708"/>
        <!-- SUGGESTED: a box estimate of the inertia (hoap2-model.md §6.1) -->
        <inertial pos="-0.025737 0.000362732 0.00556017" mass="0.49768"
                  fullinertia="0.00101 0.00033 0.00081 0 0 0"/>

        <!-- Left leg: joint 1 (yaw) → 3 (pitch) → 2 (roll) → 4 (knee) → 5 (ankle pitch) → 6 (ankle roll). -->
        <body name="lleg_hip_yaw" pos="-0.034 0.039 -0.055">
          <joint name="lleg_joint_1" axis="0 0 1" range="-0.541052 1.58825"/>
          <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
          <inertial pos="0 0 0" mass="0.039388" diaginertia="6.3e-6 6.3e-6 6.3e-6"/>
          <body name="lleg_hip_pitch" pos="0 0 0">
            <joint name="lleg_joint_3" axis="0 1 0" range="-1.43117 1.23918"/>
            <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
            <inertial pos="0 0 0" mass="0.438537" diaginertia="7.0e-5 7.0e-5 7.0e-5"/>
            <body name="lleg_thigh" pos="0 0 0">
              <joint name="lleg_joint_2" axis="1 0 0" range="-0.36652 0.541052"/>
              <inertial pos="0.0035 0.0006 -0.0033" mass="0.172696"
                        fullinertia="0.000532 0.000529 0.000112 0.000001 0.000069 -0.000005"/>
              <geom name="lleg_thigh" pos="0.013 0 -0.045" size="0.026 0.0315 0.055"/>
              <body name="lleg_shin" pos="0 0 -0.1">
                <joint name="lleg_joint_4" axis="0 1 0" range="-0.017453 2.26893"/>
                <inertial pos="0.0117225 0.00297242 -0.0429459" mass="0.285827"
                          fullinertia="0.000532 0.000529 0.000112 0.000001 0.000069 -0.000005"/>
                <geom name="lleg_shin" pos="0.008 0 -0.05" size="0.0275 0.0315 0.05"/>
                <body name="lleg_ankle" pos="0 0 -0.1">
                  <joint name="lleg_joint_5" axis="0 1 0" range="-1.06465 1.06465"/>
                  <inertial pos="0.00465209 0.000781354 0.0032429" mass="0.171128"
                            diaginertia="0.000002 0.000006 0.000004"/>
                  <body name="lleg_foot" pos="0 0 0">
                    <joint name="lleg_joint_6" axis="1 0 0" range="-0.43633 0.43633"/>
                    <!-- SUGGESTED: foot and sole pad merged (hoap2-model.md §2.1) -->
                    <inertial pos="0.0047660 -0.0000685 -0.0259101" mass="0.156753"
                              fullinertia="8.715e-5 1.5610e-4 1.7795e-4 0 -6.95e-6 0"/>
                    <geom name="lleg_foot" pos="0.01 0 -0.015" size="0.0475 0.0325 0.0195"/>
                    <geom name="lleg_sole" class="sole" pos="0.0112 0 -0.033" size="0.047 0.031 0.0075"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>

        <!-- Right leg: the same axes (not mirrored); the roll and yaw ranges are mirrored. -->
        <body name="rleg_hip_yaw" pos="-0.034 -0.039 -0.055">
          <joint name="rleg_joint_1" axis="0 0 1" range="-1.58825 0.541052"/>
          <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
          <inertial pos="0 0 0" mass="0.039388" diaginertia="6.3e-6 6.3e-6 6.3e-6"/>
          <body name="rleg_hip_pitch" pos="0 0 0">
            <joint name="rleg_joint_3" axis="0 1 0" range="-1.43117 1.23918"/>
            <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
            <inertial pos="0 0 0" mass="0.438575" diaginertia="7.0e-5 7.0e-5 7.0e-5"/>
            <body name="rleg_thigh" pos="0 0 0">
              <joint name="rleg_joint_2" axis="1 0 0" range="-0.541052 0.36652"/>
              <inertial pos="0.0034717 -0.000501018 -0.00328966" mass="0.172696"
                        fullinertia="0.000532 0.000529 0.000112 -0.000001 0.000069 0.000004"/>
              <geom name="rleg_thigh" pos="0.013 0 -0.045" size="0.026 0.0315 0.055"/>
              <body name="rleg_shin" pos="0 0 -0.1">
                <joint name="rleg_joint_4" axis="0 1 0" range="-0.017453 2.26893"/>
                <!-- The source reuses the left shin's figures, y offsets unmirrored. -->
                <inertial pos="0.0117225 0.00297242 -0.0429459" mass="0.285827"
                          fullinertia="0.000532 0.000529 0.000112 0.000001 0.000069 -0.000005"/>
                <geom name="rleg_shin" pos="0.008 0 -0.05" size="0.0275 0.0315 0.05"/>
                <body name="rleg_ankle" pos="0 0 -0.1">
                  <joint name="rleg_joint_5" axis="0 1 0" range="-1.06465 1.06465"/>
                  <inertial pos="0.00465209 0.000781354 0.0032429" mass="0.171128"
                            diaginertia="0.000002 0.000006 0.000004"/>
                  <body name="rleg_foot" pos="0 0 0">
                    <joint name="rleg_joint_6" axis="1 0 0" range="-0.43633 0.43633"/>
                    <!-- SUGGESTED: foot and sole pad merged (hoap2-model.md §2.1) -->
                    <inertial pos="0.0047660 -0.0000685 -0.0259101" mass="0.156753"
                              fullinertia="8.715e-5 1.5610e-4 1.7795e-4 0 -6.95e-6 0"/>
                    <geom name="rleg_foot" pos="0.01 0 -0.015" size="0.0475 0.0325 0.0195"/>
                    <geom name="rleg_sole" class="sole" pos="0.0112 0 -0.033" size="0.047 0.031 0.0075"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Left arm: at zero pose it points forward; arm joint 1 = +π/2 lets it hang. -->
      <body name="larm_link1" pos="-0.034 0.0995 0.09">
        <joint name="larm_joint_1" axis="0 1 0" range="-1.5882 2.6354"/>
        <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
        <inertial pos="0 0 0" mass="0.199031" diaginertia="3.2e-5 3.2e-5 3.2e-5"/>
        <body name="larm_shoulder" pos="0 0 0">
          <joint name="larm_joint_2" axis="0 0 1" range="-0.0175 1.6755"/>
          <inertial pos="0.00991179 -0.00010261 -0.00228301" mass="0.201439"
                    fullinertia="0.000258 0.000278 0.000086 0 -0.00002 0"/>
          <geom name="larm_shoulder" pos="0.0045 0 -0.021" size="0.0265 0.022 0.048"/>
          <body name="larm_upper" pos="0 0 0">
            <joint name="larm_joint_3" axis="1 0 0" range="-1.5882 1.5882"/>
            <inertial pos="0.0683622 -0.00294852 -0.0000262609" mass="0.218287"
                      fullinertia="0.000056 0.000105 0.000117 0.000002 0 0"/>
            <geom name="larm_upper" pos="0.066 0 0" size="0.0335 0.021 0.0175"/>
            <body name="larm_forearm" pos="0.101 0 0">
              <joint name="larm_joint_4" axis="0 1 0" range="-2.0071 0.01745"/>
              <inertial pos="0.0462509 -0.00506704 -0.00529933" mass="0.167592"
                        fullinertia="0.000043 0.000105 0.000120 0.000004 0.000009 -0.000003"/>
              <geom name="larm_forearm_1" pos="0.008 0 0.003" size="0.01 0.0205 0.011"/>
              <geom name="larm_forearm_2" pos="0.05 0 -0.003" size="0.03 0.021 0.015"/>
              <body name="larm_hand" pos="0.1 0 0">
                <joint name="larm_joint_5" axis="1 0 0" range="-1.0472 1.0472"/>
                <inertial pos="0 0 0" mass="0.0472"
                          fullinertia="0.000006 0.000027 0.000031 -0.000007 0 0"/>
                <geom name="larm_hand" pos="0.015 0.01 0" size="0.0311 0.0025 0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Right arm. -->
      <body name="rarm_link1" pos="-0.034 -0.0995 0.09">
        <joint name="rarm_joint_1" axis="0 1 0" range="-1.5882 2.6354"/>
        <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
        <inertial pos="0 0 0" mass="0.199031" diaginertia="3.2e-5 3.2e-5 3.2e-5"/>
        <body name="rarm_shoulder" pos="0 0 0">
          <joint name="rarm_joint_2" axis="0 0 1" range="-1.6755 0.0175"/>
          <inertial pos="0.00991179 -0.000010018 -0.00228428" mass="0.201439"
                    fullinertia="0.000258 0.000278 0.000086 0 -0.00002 0"/>
          <geom name="rarm_shoulder" pos="0.0045 0 -0.021" size="0.0265 0.022 0.048"/>
          <body name="rarm_upper" pos="0 0 0">
            <joint name="rarm_joint_3" axis="1 0 0" range="-1.5882 1.5882"/>
            <inertial pos="0.0686287 0.00296507 0.0000784781" mass="0.220645"
                      fullinertia="0.000057 0.000107 0.000118 -0.000002 0 0"/>
            <geom name="rarm_upper" pos="0.066 0 0" size="0.0335 0.021 0.0175"/>
            <body name="rarm_forearm" pos="0.101 0 0">
              <joint name="rarm_joint_4" axis="0 1 0" range="-2.0071 0.01745"/>
              <inertial pos="0.0462381 0.00506243 -0.00529577" mass="0.167552"
                        fullinertia="0.000043 0.000105 0.000119 -0.000004 0.000009 0.000003"/>
              <geom name="rarm_forearm_1" pos="0.008 0 0.003" size="0.01 0.0205 0.011"/>
              <geom name="rarm_forearm_2" pos="0.05 0 -0.003" size="0.03 0.021 0.015"/>
              <body name="rarm_hand" pos="0.1 0 0">
                <joint name="rarm_joint_5" axis="1 0 0" range="-1.0472 1.0472"/>
                <!-- The source reuses the left hand's figures, Ixy unmirrored. -->
                <inertial pos="0 0 0" mass="0.0472"
                          fullinertia="0.000006 0.000027 0.000031 -0.000007 0 0"/>
                <geom name="rarm_hand" pos="0.015 -0.01 0" size="0.0311 0.0025 0.01"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- Neck and head. -->
      <body name="neck" pos="-0.034 0 0.09">
        <joint name="head_joint_1" axis="0 0 1" range="-1.0472 1.0472"/>
        <!-- SUGGESTED: CoM on the axis, sphere r 0.02 inertia -->
        <inertial pos="0 0 0" mass="0.0208892" diaginertia="3.3e-6 3.3e-6 3.3e-6"/>
        <body name="head" pos="0.008 0 0.081">
          <joint name="head_joint_2" axis="0 1 0" range="-0.2618 1.0472"/>
          <inertial pos="0.000529511 -0.000235569 0.00394438" mass="0.0669886"
                    diaginertia="0.000047 0.000047 0.000039"/>
          <geom name="head" type="sphere" pos="0 0 -0.007" size="0.038"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="body_joint_1" joint="body_joint_1"/>
    <position name="lleg_joint_1" joint="lleg_joint_1"/>
    <position name="lleg_joint_2" joint="lleg_joint_2"/>
    <position name="lleg_joint_3" joint="lleg_joint_3"/>
    <position name="lleg_joint_4" joint="lleg_joint_4"/>
    <position name="lleg_joint_5" joint="lleg_joint_5"/>
    <position name="lleg_joint_6" joint="lleg_joint_6"/>
    <position name="rleg_joint_1" joint="rleg_joint_1"/>
    <position name="rleg_joint_2" joint="rleg_joint_2"/>
    <position name="rleg_joint_3" joint="rleg_joint_3"/>
    <position name="rleg_joint_4" joint="rleg_joint_4"/>
    <position name="rleg_joint_5" joint="rleg_joint_5"/>
    <position name="rleg_joint_6" joint="rleg_joint_6"/>
    <position name="larm_joint_1" joint="larm_joint_1"/>
    <position name="larm_joint_2" joint="larm_joint_2"/>
    <position name="larm_joint_3" joint="larm_joint_3"/>
    <position name="larm_joint_4" joint="larm_joint_4"/>
    <position name="larm_joint_5" joint="larm_joint_5"/>
    <position name="rarm_joint_1" joint="rarm_joint_1"/>
    <position name="rarm_joint_2" joint="rarm_joint_2"/>
    <position name="rarm_joint_3" joint="rarm_joint_3"/>
    <position name="rarm_joint_4" joint="rarm_joint_4"/>
    <position name="rarm_joint_5" joint="rarm_joint_5"/>
    <position name="head_joint_1" joint="head_joint_1"/>
    <position name="head_joint_2" joint="head_joint_2"/>
  </actuator>

  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accel" site="imu"/>
  </sensor>
</mujoco>
