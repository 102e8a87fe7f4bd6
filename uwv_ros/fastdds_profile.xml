<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="uwv_participant" is_default_profile="true"><rtps><builtin><discovery_config><initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>50000000</nanosec></period></initialAnnouncements><leaseAnnouncement><sec>0</sec><nanosec>250000000</nanosec></leaseAnnouncement></discovery_config></builtin></rtps></participant>
  <publisher profile_name="uwv_publisher" is_default_profile="true"><topic><resourceLimitsQos><max_samples>20000</max_samples><max_instances>1</max_instances><max_samples_per_instance>20000</max_samples_per_instance><allocated_samples>100</allocated_samples></resourceLimitsQos></topic><qos><reliability><max_blocking_time><sec>5</sec><nanosec>0</nanosec></max_blocking_time></reliability></qos><times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times></publisher>
</profiles>
