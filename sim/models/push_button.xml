<!-- d3p task push_button: press a spring-loaded button on the table. The button's placement
     (body "button_base": x, y) is randomized per episode by the task code; the cap rides a
     vertical slide joint ("button", -0.015 .. 0 m, spring to 0). Success (sim/task.cc): the
     cap held down by at least 0.008 m with a finger geom touching geom "button" for 0.2 s
     (100 consecutive substeps); latched, and the cap turns green. A cap hit by an arm link or
     the palm does not count (it did until issue 30: random joint targets passed 13/40). -->
<mujoco model="push_button">
  <include file="arm.xml"/>
  <asset>
    <material name="button_base" rgba="0.25 0.25 0.3 1"/>
    <material name="button" rgba="0.85 0.15 0.12 1"/>
  </asset>
  <worldbody>
    <body name="button_base" pos="0.5 0 0" childclass="scene">
      <geom type="box" pos="0 0 0.02" size="0.05 0.05 0.02" material="button_base"/>
      <body name="button_cap" pos="0 0 0.04">
        <joint name="button" type="slide" axis="0 0 1" range="-0.015 0" stiffness="300" springref="0" damping="3"/>
        <geom name="button" type="cylinder" pos="0 0 0.008" size="0.028 0.008" material="button" mass="0.02"/>
        <site name="button_top" pos="0 0 0.016" size="0.005" rgba="0 1 0 0" group="3"/>
      </body>
    </body>
  </worldbody>
  <contact>
    <!-- static bodies are welded to the world, so parent-child filtering does not apply -->
    <exclude body1="button_base" body2="button_cap"/>
  </contact>
</mujoco>
