<?xml version='1.0' encoding='UTF-8'?>
<!-- A world mesh with a top-face vertex at 1e9 m: refused before anything is allocated, naming the mesh's line. -->
<LandmarkList>
<landmark id = 1 x = 2.0   y = 0.5  theta = -0.5 />
<landmark id = 2 x = 2.5   y = 0.5  theta = -0.5 />
<landmark id = 1 x = 18.0  y = 19.5  theta = -0.5 />
<landmark id = 2 x = 17.5  y = 19.5  theta = -0.5 />
<landmark id = 3 x = 10.0  y = 7.5  theta = -0.5/>
<landmark id = 4 x = 10.0  y = 12.5  theta = -0.5 />
<landmark id = 5 x = 0.5   y = 10.0  theta = -0.5 />
<landmark id = 6 x = 19.5  y = 10.0  theta = -0.5 />
</LandmarkList>
<ObservationModels>
  <CamAruco2DObservationModel
    camera_range = "3.0"
    camera_half_fov = "180"
    sigma_range="0.05"
    sigma_angle="1.0"
    eta_rd="0.0"
    eta_rphi = "0.0"
    eta_thetad="0.0"
    eta_thetaphi = "0.0"
    vcLabel = "cd1"
  >
  </CamAruco2DObservationModel>
</ObservationModels>
<MotionModels>
  <!--UnicycleMotionModel
    sigmaV="0.001"
    dt= 0.1
    /> <!--No Noise-->
  <UnicycleMotionModel
    sigmaV="0.006"
    etaV="0.01"
    sigmaOmega="0.005"
    etaOmega="0.01"
    P_Wg_filename=""
    min_linear_velocity= 0.5
    max_linear_velocity= 0.5
    max_angular_velocity= 0.60
    dt= 0.1
    /> <!--omega is in radians-->
</MotionModels>
<PlanningProblem>
    <Environment
        environmentFile = "./Models/far_vertex.obj"
    />
    <Robot
        robotFile = "./Models/robot.obj"
    />
    <StartPose x = "2" y = "2" theta = "0" />
    <FIRMNodes minNodes = "20" />
    <KidnappedState x = 5 y = 15 theta = 1.57 />
</PlanningProblem>
<GoalList>
    <GoalPose  x = "17.0"   y = "17.0"  theta = "0" />
</GoalList>
