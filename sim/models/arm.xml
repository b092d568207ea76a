<!-- d3p built-in scene: a table and a Panda-like arm (7 revolute joints, parallel gripper).
     Written for d3p. Frames are world-aligned at q = 0, so each joint axis is given in world
     coordinates there: j1 z, j2 y, j3 z, j4 -y, j5 z, j6 -y, j7 -z (Panda's kinematic
     structure: 0.333 / 0.316 / 0.0825 / 0.384 / 0.088 / 0.107 m). Joint limits are Panda's.
     Units: m, kg, rad, s. The table top is the plane z = 0; the arm base stands on it at the
     origin, facing +x. Collision groups: arm geoms contype 2 / conaffinity 0 (no self
     collisions), scene geoms contype 1 / conaffinity 3. -->
<mujoco>
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="Euler" cone="elliptic" impratio="5"/>
  <visual>
    <global offwidth="128" offheight="128"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.32 0.34 0.38" rgb2="0.26 0.28 0.31" width="64" height="64"/>
    <material name="floor" texture="floor" texrepeat="6 6"/>
    <material name="table" rgba="0.62 0.5 0.38 1"/>
    <material name="link" rgba="0.92 0.92 0.94 1"/>
    <material name="joint" rgba="0.2 0.2 0.22 1"/>
    <material name="finger" rgba="0.15 0.15 0.17 1"/>
  </asset>
  <default>
    <default class="arm">
      <joint damping="40" armature="0.1"/>
      <geom type="capsule" contype="2" conaffinity="0" material="link" density="600" condim="3"/>
      <position kp="1200" ctrllimited="true"/>
    </default>
    <default class="finger">
      <joint type="slide" range="0 0.04" damping="4" armature="0.01"/>
      <geom type="box" contype="2" conaffinity="0" material="finger" mass="0.05" condim="4"
            friction="1.5 0.05 0.001" solref="0.005 1"/>
      <position kp="400" ctrlrange="0 0.04" forcelimited="true" forcerange="-25 25"/>
    </default>
    <default class="scene">
      <geom contype="1" conaffinity="3" condim="3"/>
    </default>
  </default>
  <worldbody>
    <light name="top" pos="0.4 0 2.0" dir="0 0 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <geom name="floor" class="scene" type="plane" pos="0 0 -0.76" size="3 3 0.1" material="floor"/>
    <geom name="table" class="scene" type="box" pos="0.45 0 -0.03" size="0.65 0.7 0.03" material="table"/>
    <geom name="table_leg" class="scene" type="box" pos="0.45 0 -0.4" size="0.5 0.5 0.34" material="table" contype="0" conaffinity="0"/>
    <camera name="front" pos="1.0 -1.0 0.9" xyaxes="0.838 0.545 0 -0.261 0.401 0.878" fovy="55"/>
    <body name="base" childclass="arm">
      <geom name="base" type="cylinder" size="0.07 0.05" pos="0 0 0.05" material="joint" contype="0"/>
      <body name="link1" pos="0 0 0.333">
        <joint name="joint1" axis="0 0 1" range="-2.8973 2.8973"/>
        <geom fromto="0 0 -0.23 0 0 -0.03" size="0.06"/>
        <body name="link2">
          <joint name="joint2" axis="0 1 0" range="-1.7628 1.7628"/>
          <geom fromto="0 -0.06 0 0 0.06 0" size="0.06" material="joint"/>
          <geom fromto="0 0 0.03 0 0 0.2" size="0.055"/>
          <body name="link3" pos="0 0 0.316">
            <joint name="joint3" axis="0 0 1" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.08 0 0 0 " size="0.05"/>
            <geom fromto="0 0 0 0.0825 0 0" size="0.05"/>
            <body name="link4" pos="0.0825 0 0">
              <joint name="joint4" axis="0 -1 0" range="-3.0718 -0.0698"/>
              <geom fromto="0 -0.055 0 0 0.055 0" size="0.055" material="joint"/>
              <geom fromto="-0.0825 0 0.06 -0.0825 0 0.25" size="0.05"/>
              <body name="link5" pos="-0.0825 0 0.384">
                <joint name="joint5" axis="0 0 1" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.1 0 0 0" size="0.045"/>
                <body name="link6">
                  <joint name="joint6" axis="0 -1 0" range="-0.0175 3.7525"/>
                  <geom fromto="0 -0.05 0 0 0.05 0" size="0.045" material="joint"/>
                  <geom fromto="0 0 0 0.088 0 0" size="0.04"/>
                  <body name="link7" pos="0.088 0 0">
                    <joint name="joint7" axis="0 0 -1" range="-2.8973 2.8973"/>
                    <geom fromto="0 0 0 0 0 -0.07" size="0.04" material="joint"/>
                    <body name="hand" pos="0 0 -0.107" quat="0 1 0 0">
                      <geom name="palm" type="box" pos="0 0 0.03" size="0.03 0.05 0.025" material="link"/>
                      <camera name="wrist" pos="0.05 0 0.05" xyaxes="0 1 0 0.966 0 0.26" fovy="75"/>
                      <site name="tcp" pos="0 0 0.103" size="0.005" rgba="1 0 0 0" group="3"/>
                      <body name="left_finger" pos="0 0 0.058" childclass="finger">
                        <joint name="finger_left" axis="0 1 0"/>
                        <geom name="finger_left" pos="0 0.008 0.027" size="0.01 0.008 0.027"/>
                      </body>
                      <body name="right_finger" pos="0 0 0.058" childclass="finger">
                        <joint name="finger_right" axis="0 -1 0"/>
                        <geom name="finger_right" pos="0 -0.008 0.027" size="0.01 0.008 0.027"/>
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
  <actuator>
    <position name="joint1" class="arm" joint="joint1" ctrlrange="-2.8973 2.8973"/>
    <position name="joint2" class="arm" joint="joint2" ctrlrange="-1.7628 1.7628"/>
    <position name="joint3" class="arm" joint="joint3" ctrlrange="-2.8973 2.8973"/>
    <position name="joint4" class="arm" joint="joint4" ctrlrange="-3.0718 -0.0698"/>
    <position name="joint5" class="arm" joint="joint5" ctrlrange="-2.8973 2.8973"/>
    <position name="joint6" class="arm" joint="joint6" ctrlrange="-0.0175 3.7525"/>
    <position name="joint7" class="arm" joint="joint7" ctrlrange="-2.8973 2.8973"/>
    <position name="finger_left" class="finger" joint="finger_left"/>
    <position name="finger_right" class="finger" joint="finger_right"/>
  </actuator>
</mujoco>
