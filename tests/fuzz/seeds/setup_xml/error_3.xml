<?xml version='1.0' encoding='UTF-8'?>
<LandmarkList>
<landmark id = 7 x = 1.5   y = 2.5  theta = -0.5 />
<landmark id=8 x='3' y="4"/>
<landmark id = 9 x = 5 y = 8.5/>
</LandmarkList>
<ObservationModels>
  <CamAruco2DObservationModel
    camera_range = "3.0" camera_half_fov = 90
    sigma_range="0.1" sigma_angle="2.0"
    eta_rd="0.01" eta_rphi = "0.1" eta_thetad="0.02" eta_thetaphi = "0.0"
  >
  </CamAruco2DObservationModel>
</ObservationModels>
<MotionModels>
  <!--UnicycleMotionModel
    sigmaV="9" etaV="9" sigmaOmega="9" etaOmega="9"
    max_linear_velocity= 9
    max_angular_velocity= 9
    dt= 9
    /> <!--No Noise-->
  <UnicycleMotionModel
    sigmaV="0.01" etaV="0.02" sigmaOmega="0.03" etaOmega="0.04"
    max_linear_velocity= 0.4
    max_angular_velocity= 0.5
    dt= 0.2
    /> <!--omega is in radians-->
    <!--wind_noise_pos="1.000"
    wind_noise_ang="7.0"
</MotionModels>
<PlanningProblem>
  <Environment environmentFile = ./Models/box_world.obj />
  <StartPose x = 1 y = 1 theta = 0 />
  <FIRMNodes minNodes = "12"/>
  <KidnappedState
      x = 8 y = 8 theta = 7.0
  />
</PlanningProblem>
<GoalList>
  <GoalPose x = "9" y = "1" theta = "0" />
  <GoalPose x = "5" y = "5" theta = "0" />
</GoalList>