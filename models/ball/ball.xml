<!--
  ITF type 2 tennis ball: 6.7 cm, 57 g, optic yellow felt. Numbers: README.md.
  sim/scene.py attaches one copy per ball on a freejoint.
-->
<mujoco model="ball">
  <compiler angle="radian"/>
  <asset>
    <material name="felt" rgba="0.87 1.0 0.31 1" specular="0.05" shininess="0.05"/>
  </asset>
  <worldbody>
    <body name="ball">
      <!-- I = 0.56 m r^2: a 6 mm shell (ballbot.geometry.regulation_ball). -->
      <inertial pos="0 0 0" mass="0.057" diaginertia="3.582e-5 3.582e-5 3.582e-5"/>
      <!-- Contacts: priority 1 makes the ball's parameters govern its contacts with the court,
           net and car (the rubber rollers have priority 2). solref 0.04 / 0.098 gives a 1.41 m
           rebound from 2.54 m at a 2 ms step; condim 6 adds rolling resistance of felt. -->
      <geom name="ball" type="sphere" size="0.0335" material="felt" contype="4" conaffinity="15"
            condim="6" friction="0.7 0.005 0.001" solref="0.04 0.098" priority="1"/>
    </body>
  </worldbody>
</mujoco>
