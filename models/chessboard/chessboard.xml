<!--
  A printed chessboard calibration target on foam board: 9x6 inner corners, 25 mm squares, a
  one-square white margin (an A4 print). Numbers: README.md.

  The picture here is a flat stand-in so the file loads on its own; sim/chessboard_views.py
  sizes the face and the backing for the board it is asked for and writes the picture
  (ballbot.hal.chessboard.board_image) into the compiled model's texture memory.
-->
<mujoco model="chessboard">
  <compiler angle="radian"/>
  <asset>
    <texture name="board" type="2d" builtin="flat" width="16" height="16" rgb1="1 1 1"/>
    <!-- Matte paper: no specular highlight to wash out squares. -->
    <material name="board" texture="board" texrepeat="1 1" texuniform="false" specular="0"
              shininess="0" reflectance="0"/>
  </asset>
  <worldbody>
    <!-- The printed face is the plane's +z side: MuJoCo maps the picture's row 0 to +y and
         column 0 to -x. The 5 mm foam backing sits just behind it. -->
    <body name="board">
      <geom name="face" type="plane" size="0.150 0.1125 0.01" material="board" contype="0"
            conaffinity="0" group="2"/>
      <geom name="backing" type="box" size="0.150 0.1125 0.0025" pos="0 0 -0.003"
            rgba="0.85 0.85 0.82 1" contype="0" conaffinity="0" mass="0.1" group="2"/>
    </body>
  </worldbody>
</mujoco>
