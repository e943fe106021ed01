<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS participant profile: more initial discovery announcements, so a new process is
     discovered in ~0.3 s instead of occasionally ~2.7 s (docs/ros.md, "Discovery").
     Use: export FASTDDS_DEFAULT_PROFILES_FILE=<this file> -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
