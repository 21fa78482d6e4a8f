<!-- A pale stone on the court: round and small like a ball, but grey. Collides like the court. -->
<mujoco model="stone">
  <worldbody>
    <geom name="stone" type="ellipsoid" size="0.035 0.028 0.02" pos="0 0 0.02"
          rgba="0.62 0.60 0.55 1" contype="1" conaffinity="6"/>
  </worldbody>
</mujoco>
