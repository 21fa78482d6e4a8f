<!--
  ITF hard court with run-off and a windscreened fence (ITF Rules of Tennis, Rule 1 and
  Appendix IV). Numbers: README.md; tests check them against ballbot/geometry.py.

  The surface texture here is a flat stand-in so the file loads on its own; sim/scene.py
  always replaces it with the line texture rasterized from ballbot.geometry (1 cm texels).
-->
<mujoco model="court">
  <compiler angle="radian"/>
  <asset>
    <texture name="surface" type="2d" builtin="flat" width="16" height="16"
             rgb1="0.23 0.42 0.33"/>
    <material name="surface" texture="surface" texrepeat="1 1" texuniform="false"
              specular="0.05" shininess="0.05"/>
    <material name="windscreen" rgba="0.07 0.17 0.11 1" specular="0" shininess="0"/>
  </asset>
  <worldbody>
    <!-- Ground: 36.57 x 18.29 m, court plus 6.40 m behind each baseline and 3.66 m beside
         each sideline. Acrylic hard court: rubber tyres about 0.8-1.0 (the tyre's own). -->
    <geom name="ground" type="plane" size="18.285 9.145 0.1" material="surface" contype="1"
          conaffinity="6" friction="0.8 0.005 0.0001"/>
    <!-- Fence with windscreen, 3 m high, its inner faces on the boundary of the run-off. Half
         a metre thick (outwards): a car pressed into a corner turns in its contacts, and a
         4 cm box let its rear axle pass the face, after which the contact pushed it through. -->
    <geom name="fence_far" type="box" size="0.25 9.645 1.5" pos="18.535 0 1.5"
          material="windscreen" contype="1" conaffinity="6"/>
    <geom name="fence_near" type="box" size="0.25 9.645 1.5" pos="-18.535 0 1.5"
          material="windscreen" contype="1" conaffinity="6"/>
    <geom name="fence_left" type="box" size="18.785 0.25 1.5" pos="0 9.395 1.5"
          material="windscreen" contype="1" conaffinity="6"/>
    <geom name="fence_right" type="box" size="18.785 0.25 1.5" pos="0 -9.395 1.5"
          material="windscreen" contype="1" conaffinity="6"/>
  </worldbody>
</mujoco>
