<!-- d3p task open_drawer: pull the drawer of a cabinet open by its handle. The cabinet's
     placement (body "cabinet": x, y, yaw) is randomized per episode by the task code; the
     drawer slides along the cabinet's -x (joint "drawer", 0 .. 0.22 m). Success (sim/task.cc):
     drawer open by at least 0.15 m while the handle is grasped (gripper commanded closed, both
     finger geoms touching geom "handle"), at least 0.10 m of the opening made while grasped. A
     drawer knocked open by the arm does not count (it did until issue 30: random joint targets
     passed 36/40). -->
<mujoco model="open_drawer">
  <include file="arm.xml"/>
  <asset>
    <material name="cabinet" rgba="0.55 0.36 0.24 1"/>
    <material name="drawer" rgba="0.78 0.62 0.42 1"/>
    <material name="handle" rgba="0.75 0.75 0.8 1"/>
  </asset>
  <worldbody>
    <body name="cabinet" pos="0.67 0 0" childclass="scene">
      <geom type="box" pos="0 0 0.005" size="0.15 0.16 0.005" material="cabinet"/>
      <geom type="box" pos="0 0 0.275" size="0.15 0.16 0.005" material="cabinet"/>
      <geom type="box" pos="0 0.155 0.14" size="0.15 0.005 0.14" material="cabinet"/>
      <geom type="box" pos="0 -0.155 0.14" size="0.15 0.005 0.14" material="cabinet"/>
      <geom type="box" pos="0.145 0 0.14" size="0.005 0.15 0.14" material="cabinet"/>
      <geom type="box" pos="-0.145 0 0.235" size="0.005 0.15 0.035" material="cabinet"/>
      <geom type="box" pos="-0.145 0 0.03" size="0.005 0.15 0.02" material="cabinet"/>
      <body name="drawer">
        <joint name="drawer" type="slide" axis="-1 0 0" range="0 0.22" damping="6" frictionloss="1.5" armature="0.05"/>
        <geom name="drawer_front" type="box" pos="-0.145 0 0.125" size="0.005 0.145 0.072" material="drawer" mass="0.3"/>
        <geom type="box" pos="0 0 0.06" size="0.135 0.14 0.005" material="drawer" mass="0.1"/>
        <geom type="box" pos="0 0.135 0.1" size="0.135 0.005 0.035" material="drawer" mass="0.05"/>
        <geom type="box" pos="0 -0.135 0.1" size="0.135 0.005 0.035" material="drawer" mass="0.05"/>
        <geom type="box" pos="0.13 0 0.1" size="0.005 0.14 0.035" material="drawer" mass="0.05"/>
        <geom type="box" pos="-0.185 0.055 0.125" size="0.035 0.006 0.006" material="handle" mass="0.02"/>
        <geom type="box" pos="-0.185 -0.055 0.125" size="0.035 0.006 0.006" material="handle" mass="0.02"/>
        <geom name="handle" type="box" pos="-0.22 0 0.125" size="0.008 0.07 0.008" material="handle" mass="0.02" friction="1.5 0.05 0.001"/>
        <site name="handle" pos="-0.22 0 0.125" size="0.005" rgba="0 1 0 0" group="3"/>
      </body>
    </body>
  </worldbody>
  <contact>
    <!-- static bodies are welded to the world, so parent-child filtering does not apply -->
    <exclude body1="cabinet" body2="drawer"/>
  </contact>
</mujoco>
