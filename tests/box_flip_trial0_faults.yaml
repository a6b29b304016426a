{
 "version": 1,
 "faults": [
  {
   "type": "object_pose_error",
   "object": "box",
   "offset_m": [
    -0.0015797104852245368,
    0.012640909430457498,
    0.0
   ],
   "rotation_deg": [
    0.0,
    0.0,
    0.6146028590429203
   ]
  },
  {
   "type": "slip",
   "object": "box",
   "after": "first_grasp",
   "offset_m": [
    -0.012199053588004086,
    0.0,
    0.0
   ],
   "rotation_deg": [
    0.0,
    -6.066357757671799,
    0.0
   ]
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint1",
   "offset_rad": -0.010872499829308458
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint2",
   "offset_rad": 0.016317071082430645
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint3",
   "offset_rad": 0.017148085531751386
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint4",
   "offset_rad": 0.014593108928598882
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint5",
   "offset_rad": -0.017263578446997732
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint6",
   "offset_rad": 0.005994237810747696
  },
  {
   "type": "joint_offset",
   "joint": "left/panda_joint7",
   "offset_rad": 0.0005663934229092594
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint1",
   "offset_rad": -0.013412488293872607
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint2",
   "offset_rad": 0.012307702229625078
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint3",
   "offset_rad": -0.01994419871578422
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint4",
   "offset_rad": -0.013710839689613894
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint5",
   "offset_rad": 0.013768934611418801
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint6",
   "offset_rad": -0.0027019301004482243
  },
  {
   "type": "joint_offset",
   "joint": "right/panda_joint7",
   "offset_rad": 0.010507086449514518
  },
  {
   "type": "vision_noise",
   "position_m": 0.0009716707176635782,
   "angle_deg": 0.8894878343490003
  },
  {
   "type": "vision_latency",
   "latency_s": 0.09340435159562498
  },
  {
   "type": "vision_dropout",
   "probability": 0.10733855901272106
  }
 ]
}
