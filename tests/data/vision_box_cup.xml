<!-- Vision tests: a box and a hollow-looking cup (ring of boxes) on a table, a gripper box in
     geom group 4, two cameras 10 cm apart; the right camera is rolled by 2 deg (R != I). -->
<mujoco><visual><headlight ambient=".4 .4 .4" diffuse=".6 .6 .6" specular="0 0 0"/></visual>
<worldbody><light pos="0 0 2" dir="0 0 -1" diffuse=".5 .5 .5"/>
<geom name="table" type="plane" size="1 1 .1" rgba=".6 .55 .5 1"/>
<body name="obj_box" pos="0.08 0.02 .05"><geom type="box" size=".04 .03 .05" rgba=".8 .2 .2 1"/></body>
<body name="obj_cup" pos="-0.08 0 0">
 <geom type="box" size=".04 .04 .004" pos="0 0 .004" rgba=".2 .4 .8 1"/>
 <geom type="box" size=".005 .04 .045" pos=".035 0 .045" rgba=".2 .4 .8 1"/>
 <geom type="box" size=".005 .04 .045" pos="-.035 0 .045" rgba=".2 .4 .8 1"/>
 <geom type="box" size=".03 .005 .045" pos="0 .035 .045" rgba=".2 .4 .8 1"/>
 <geom type="box" size=".03 .005 .045" pos="0 -.035 .045" rgba=".2 .4 .8 1"/>
</body>
<body name="gripper" pos="0 0 .12"><geom type="box" size=".02 .02 .02" group="4" rgba="0 1 0 1"/></body>
<camera name="left" pos="-0.05 -0.45 0.45" xyaxes="1 0 0 0 0.7071 0.7071" fovy="45"/>
<camera name="right" pos="0.05 -0.45 0.45" euler="45 0 2" fovy="45"/>
</worldbody></mujoco>
