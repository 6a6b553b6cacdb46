<!--
  Franka Emika Panda arm with its parallel gripper, written for occluded-grasp.

  Kinematics, inertials, joint dynamics and actuator limits follow the robosuite 1.2 Panda as
  patched by the original code (Wenxuan-Zhou/ungraspable, ungraspable/robosuite_env/single_arm.py). Collision geometry is made of
  primitives fitted by eye to the real link shapes: primitive contacts are far cheaper than mesh
  contacts, and the arm only ever touches the bin rim, so millimetre accuracy does not matter.

  Collision classes (contype / conaffinity):
    arm links  2 / 1  collide with the scene and the gripper, never with each other;
    gripper    1 / 1  collide with everything (self-contact of the fingers is excluded below);
    scene      1 / 1  (declared in scene.xml).
-->
<mujocoinclude>
  <default>
    <default class="panda">
      <joint axis="0 0 1" limited="true"/>
      <default class="panda_link">
        <geom type="capsule" contype="2" conaffinity="1" group="0" rgba="0.95 0.95 0.95 1"/>
      </default>
      <default class="panda_gripper">
        <geom contype="1" conaffinity="1" condim="4" friction="3 0.015 0.0003" group="0"
              rgba="0.2 0.2 0.2 1"/>
        <default class="finger_pad">
          <geom type="box" size="0.008 0.004 0.008" solref="0.01 0.5" rgba="0.1 0.1 0.1 1"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
  <body name="link0" childclass="panda">
    <inertial pos="0 0 0.05" mass="4" diaginertia="0.4 0.4 0.4"/>
    <geom class="panda_link" name="link0_collision" type="cylinder" size="0.06 0.07" pos="0 0 0.07"/>
    <body name="link1" pos="0 0 0.333">
      <inertial pos="0 0 -0.07" mass="3" diaginertia="0.3 0.3 0.3"/>
      <joint name="joint1" range="-2.8973 2.8973" damping="0.0628" frictionloss="0.273075" armature="5.0"/>
      <geom class="panda_link" name="link1_collision" size="0.06" fromto="0 0 -0.19 0 0 -0.02"/>
      <body name="link2" quat="0.707107 -0.707107 0 0">
        <inertial pos="0 -0.1 0" mass="3" diaginertia="0.3 0.3 0.3"/>
        <joint name="joint2" range="-1.7628 1.7628" damping="0.2088" frictionloss="0.43612" armature="2.5"/>
        <geom class="panda_link" name="link2_housing" size="0.06" fromto="0 0 -0.06 0 0 0.06"/>
        <geom class="panda_link" name="link2_collision" size="0.06" fromto="0 0 0 0 -0.19 0"/>
        <body name="link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0">
          <inertial pos="0.04 0 -0.05" mass="2" diaginertia="0.2 0.2 0.2"/>
          <joint name="joint3" range="-2.8973 2.8973" damping="0.0361" frictionloss="0.32034" armature="1.666667"/>
          <geom class="panda_link" name="link3_collision" size="0.06" fromto="0 0 -0.15 0 0 -0.03"/>
          <geom class="panda_link" name="link3_elbow" size="0.055" fromto="0 0 -0.03 0.0825 0 0"/>
          <body name="link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0">
            <inertial pos="-0.04 0.05 0" mass="2" diaginertia="0.2 0.2 0.2"/>
            <joint name="joint4" range="-3.0718 -0.0698" damping="0.2174" frictionloss="0.6397" armature="1.25"/>
            <geom class="panda_link" name="link4_housing" size="0.055" fromto="0 0 -0.055 0 0 0.055"/>
            <geom class="panda_link" name="link4_collision" size="0.055" fromto="0 0 0 -0.07 0.1 0"/>
            <body name="link5" pos="-0.0825 0.384 0" quat="0.707107 -0.707107 0 0">
              <inertial pos="0 0 -0.15" mass="2" diaginertia="0.2 0.2 0.2"/>
              <joint name="joint5" range="-2.8973 2.8973" damping="0.1021" frictionloss="0.41952" armature="1.0"/>
              <geom class="panda_link" name="link5_collision" size="0.05" fromto="0 0 -0.26 0 0 -0.04"/>
              <geom class="panda_link" name="link5_wrist" size="0.04" fromto="0 0.08 -0.22 0 0.08 -0.13"/>
              <body name="link6" quat="0.707107 0.707107 0 0">
                <inertial pos="0.06 0 0" mass="1.5" diaginertia="0.1 0.1 0.1"/>
                <joint name="joint6" range="-0.0175 3.7525" damping="0.00016128" frictionloss="0.151505" armature="0.833333"/>
                <geom class="panda_link" name="link6_housing" size="0.05" fromto="0 0 -0.045 0 0 0.02"/>
                <geom class="panda_link" name="link6_collision" size="0.045" fromto="0 0 0 0.088 0 0"/>
                <body name="link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0">
                  <inertial pos="0 0 0.08" mass="0.5" diaginertia="0.05 0.05 0.05"/>
                  <joint name="joint7" range="-2.8973 2.8973" damping="0.0632" frictionloss="0.282445" armature="0.714286"/>
                  <geom class="panda_link" name="link7_collision" size="0.045" fromto="0 0 -0.03 0 0 0.055"/>
                  <body name="right_hand" pos="0 0 0.107" quat="0.92388 0 0 -0.382683">
                    <inertial pos="0 0 0" mass="0.5" diaginertia="0.05 0.05 0.05"/>
                    <!-- The hand base ("gripper0_right_gripper" in the original). Its pose is the
                         achieved goal; its x axis is the finger-opening axis. -->
                    <body name="hand" quat="0.707107 0 0 -0.707107">
                      <inertial pos="0 0 0.17" quat="0.707107 0.707107 0 0" mass="0.3" diaginertia="0.09 0.07 0.05"/>
                      <geom class="panda_gripper" name="hand_collision" type="box" size="0.1 0.03 0.026" pos="0 0 0.026"/>
                      <geom class="panda_gripper" name="hand_mount" type="cylinder" size="0.04 0.005" pos="0 0 0.005"/>
                      <site name="hand_site" size="0.005" rgba="0 0 1 0" group="3"/>
                      <site name="grip_site" pos="0 0 0.097" size="0.005" rgba="1 0 0 0.5" group="3"/>
                      <!-- Finger bodies sit at the same point; each slides along its local y, which
                           is the hand's -x. Joint value = inner-face offset from the hand's centre plane. -->
                      <body name="left_finger" pos="0 0 0.0524" quat="0.707107 0 0 0.707107">
                        <inertial pos="0 0 0.05" mass="0.1" diaginertia="0.01 0.01 0.005"/>
                        <joint name="finger_joint1" type="slide" axis="0 1 0" range="0 0.04"
                               damping="100" armature="1.0" frictionloss="1.0"/>
                        <geom class="panda_gripper" name="left_finger_collision" type="box"
                              size="0.01 0.007 0.027" pos="0 0.009 0.027"/>
                        <geom class="finger_pad" name="left_pad_collision" pos="0 0.0035 0.041"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.0524" quat="0.707107 0 0 0.707107">
                        <inertial pos="0 0 0.05" mass="0.1" diaginertia="0.01 0.01 0.005"/>
                        <joint name="finger_joint2" type="slide" axis="0 1 0" range="-0.04 0"
                               damping="100" armature="1.0" frictionloss="1.0"/>
                        <geom class="panda_gripper" name="right_finger_collision" type="box"
                              size="0.01 0.007 0.027" pos="0 -0.009 0.027"/>
                        <geom class="finger_pad" name="right_pad_collision" pos="0 -0.0035 0.041"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
  </worldbody>

  <contact>
    <exclude body1="left_finger" body2="right_finger"/>
  </contact>

  <actuator>
    <!-- Torque motors; the controller output is clipped to the same ranges. -->
    <motor name="joint1_motor" joint="joint1" ctrlrange="-80 80"/>
    <motor name="joint2_motor" joint="joint2" ctrlrange="-80 80"/>
    <motor name="joint3_motor" joint="joint3" ctrlrange="-80 80"/>
    <motor name="joint4_motor" joint="joint4" ctrlrange="-80 80"/>
    <motor name="joint5_motor" joint="joint5" ctrlrange="-80 80"/>
    <motor name="joint6_motor" joint="joint6" ctrlrange="-12 12"/>
    <motor name="joint7_motor" joint="joint7" ctrlrange="-12 12"/>
    <!-- Saturated position servos, like the original's kp 1e6 / 20 N fingers but with a gain
         (1e4 N/m, saturating at 2 mm error) that stays stable at a 2 ms time step. -->
    <position name="finger1_servo" joint="finger_joint1" kp="10000" ctrlrange="0 0.04"
              forcelimited="true" forcerange="-20 20"/>
    <position name="finger2_servo" joint="finger_joint2" kp="10000" ctrlrange="-0.04 0"
              forcelimited="true" forcerange="-20 20"/>
  </actuator>
</mujocoinclude>
