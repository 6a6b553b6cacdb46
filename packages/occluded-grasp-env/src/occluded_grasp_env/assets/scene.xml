<!--
  The occluded-grasping scene: a Panda at the world origin, a bin on a table in front of it, a box
  resting on the bin floor against the far (+x) wall, and a see-through "target" gripper that shows
  the goal grasp.

  Numbers follow the original code's bin arena (Wenxuan-Zhou/ungraspable,
  ungraspable/robosuite_env/bin_arena.py and base_env.py). The bin body's origin is the centre of the bin floor's
  upper surface ("table_offset" in the original); moving that body (domain randomization) moves the
  bin walls and the table with it. Physics options are set by the chosen preset at load time
  (occluded_grasp_env.physics), not here. The box size and mass are set at load time too.
-->
<mujoco model="occluded_grasp">
  <compiler angle="radian" autolimits="true" inertiagrouprange="0 0"/>

  <visual>
    <global offwidth="1280" offheight="1280"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.85 0.9 0.95" rgb2="0.4 0.5 0.6"
             width="256" height="256"/>
    <texture name="floor_tex" type="2d" builtin="checker" rgb1="0.55 0.55 0.58" rgb2="0.45 0.45 0.48"
             width="256" height="256"/>
    <material name="floor_mat" texture="floor_tex" texrepeat="6 6" reflectance="0.05"/>
    <material name="light_wood" rgba="0.82 0.68 0.5 1" specular="0.2"/>
    <material name="table_mat" rgba="0.35 0.3 0.27 1"/>
    <material name="box_red" rgba="0.75 0.2 0.15 1" specular="0.4" shininess="0.1"/>
    <material name="target_mat" rgba="0.2 0.85 0.3 0.35"/>
  </asset>

  <include file="panda.xml"/>

  <default>
    <default class="scene">
      <geom contype="1" conaffinity="1" condim="3" group="0"/>
      <default class="bin_wall">
        <geom type="box" friction="0.3 0.005 0.0001" priority="1" material="light_wood"/>
      </default>
    </default>
    <default class="target">
      <geom contype="0" conaffinity="0" group="2" material="target_mat" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light name="light1" pos="1.5 1 3.265" dir="0 -0.15 -1" diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3"
           castshadow="false"/>
    <light name="light2" pos="-2.5 -3 3.265" dir="0 0 -1" diffuse="0.8 0.8 0.8" specular="0.3 0.3 0.3"
           castshadow="false"/>
    <geom name="floor" class="scene" type="plane" size="3 3 0.125" pos="0.5 0 -0.735" material="floor_mat"/>

    <body name="bin" pos="0.5 0 0.065" childclass="scene">
      <geom name="bin_bottom_collision" class="bin_wall" size="0.245 0.29 0.01" pos="0 0 -0.01"/>
      <geom name="bin_front_collision" class="bin_wall" size="0.01 0.29 0.0535" pos="0.235 0 0.0535"/>
      <geom name="bin_back_collision" class="bin_wall" size="0.01 0.29 0.0535" pos="-0.235 0 0.0535"/>
      <geom name="bin_left_collision" class="bin_wall" size="0.245 0.01 0.0535" pos="0 -0.28 0.0535"/>
      <geom name="bin_right_collision" class="bin_wall" size="0.245 0.01 0.0535" pos="0 0.28 0.0535"/>
      <geom name="table_collision" type="box" size="0.325 0.37 0.025" pos="0 0 -0.045"
            friction="1 0.005 0.0001" material="table_mat"/>
      <geom name="table_leg1" type="cylinder" size="0.025 0.3775" pos="0.225 0.27 -0.4475"
            contype="0" conaffinity="0" group="1" material="table_mat"/>
      <geom name="table_leg2" type="cylinder" size="0.025 0.3775" pos="-0.225 0.27 -0.4475"
            contype="0" conaffinity="0" group="1" material="table_mat"/>
      <geom name="table_leg3" type="cylinder" size="0.025 0.3775" pos="0.225 -0.27 -0.4475"
            contype="0" conaffinity="0" group="1" material="table_mat"/>
      <geom name="table_leg4" type="cylinder" size="0.025 0.3775" pos="-0.225 -0.27 -0.4475"
            contype="0" conaffinity="0" group="1" material="table_mat"/>
    </body>

    <!-- Size, mass and inertia are written at load time from the episode's randomization. -->
    <body name="object" pos="0.65 0 0.09">
      <freejoint name="object_joint"/>
      <geom name="object_collision" class="scene" type="box" size="0.075 0.1 0.025"
            friction="1 0.005 0.0001" solref="0.02 1" solimp="0.9 0.95 0.001" material="box_red"/>
    </body>

    <!-- Visual-only goal marker: where the hand base should be. Moved once per env step. -->
    <body name="target" mocap="true" pos="0.5 0 0.5">
      <geom class="target" name="target_hand" type="box" size="0.1 0.03 0.026" pos="0 0 0.026"/>
      <geom class="target" name="target_left_finger" type="box" size="0.007 0.01 0.027" pos="-0.049 0 0.0794"/>
      <geom class="target" name="target_right_finger" type="box" size="0.007 0.01 0.027" pos="0.049 0 0.0794"/>
      <site name="target_grip_site" pos="0 0 0.097" size="0.006" rgba="0.2 0.85 0.3 0.6" group="2"/>
    </body>

    <camera name="frontview" pos="2.1 0 0.715" quat="0.56 0.43 0.43 0.56"/>
    <camera name="birdview" pos="0.3 0 2.265" quat="0.7071 0 0 0.7071"/>
    <camera name="agentview" pos="1.0 0 0.715" quat="0.653 0.271 0.271 0.653"/>
    <camera name="sideview" pos="0.44348 1.27612 0.75296" quat="0.009905 0.006878 0.591223 0.806418"/>
  </worldbody>
</mujoco>
