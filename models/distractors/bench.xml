<!-- A players' bench (1.8 x 0.4 m, seat at 0.45 m) at the side of the court. -->
<mujoco model="bench">
  <default>
    <geom contype="1" conaffinity="6" rgba="0.55 0.35 0.2 1"/>
  </default>
  <worldbody>
    <geom name="seat" type="box" size="0.9 0.2 0.02" pos="0 0 0.45"/>
    <geom name="back" type="box" size="0.9 0.02 0.2" pos="0 0.19 0.7"/>
    <geom name="leg_left" type="box" size="0.03 0.18 0.215" pos="0.8 0 0.215"
          rgba="0.25 0.25 0.25 1"/>
    <geom name="leg_right" type="box" size="0.03 0.18 0.215" pos="-0.8 0 0.215"
          rgba="0.25 0.25 0.25 1"/>
  </worldbody>
</mujoco>
