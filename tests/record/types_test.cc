// The ROS 2 type table of d3p record against the descriptors idlc generated, topic-name mangling
// and the DDS domain.
#include "record/types.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace d3p::record::internal {
namespace {

TEST(RosTypes, NamesMatchTheIdlcDescriptorsAndRos2Mangling) {
  ASSERT_GE(RosTypes().size(), 9u);
  for (const RosType& t : RosTypes()) {
    EXPECT_STREQ(t.desc->m_typename, t.dds_name);
    // pkg/msg/Name <-> pkg::msg::dds_::Name_
    std::string ros = t.ros_name;
    size_t a = ros.find('/'), b = ros.rfind('/');
    EXPECT_EQ(std::string(t.dds_name),
              ros.substr(0, a) + "::msg::dds_::" + ros.substr(b + 1) + "_");
    EXPECT_EQ(FindRosType(t.ros_name), &t);
    EXPECT_EQ(FindDdsType(t.dds_name), &t);
  }
  EXPECT_EQ(FindRosType("sensor_msgs/msg/Imu"), nullptr);
  EXPECT_EQ(DdsTopicName("/camera/image_raw"), "rt/camera/image_raw");
  EXPECT_EQ(RosTopicName("rt/camera/image_raw"), "/camera/image_raw");
  EXPECT_EQ(RosTopicName("DCPSPublication"), "");
  EXPECT_THROW(DdsTopicName("camera"), std::invalid_argument);
}

TEST(RosTypes, DomainFollowsRosDomainId) {
  unsetenv("ROS_DOMAIN_ID");
  EXPECT_EQ(DomainId(-1), 0);
  EXPECT_EQ(DomainId(7), 7);
  setenv("ROS_DOMAIN_ID", "42", 1);
  EXPECT_EQ(DomainId(-1), 42);
  setenv("ROS_DOMAIN_ID", "x", 1);
  EXPECT_THROW(DomainId(-1), std::invalid_argument);
  unsetenv("ROS_DOMAIN_ID");
  EXPECT_THROW(DomainId(300), std::invalid_argument);
}

}  // namespace
}  // namespace d3p::record::internal
