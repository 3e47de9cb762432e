#include <gtest/gtest.h>

#include <evmocap/core/error.hpp>

namespace evmocap {
namespace {

TEST(Error, WhatNamesFileAndByteOffset) {
  const FormatError e("truncated packet", "rec.aedat4", 4096);
  EXPECT_STREQ(e.what(), "rec.aedat4: truncated packet at byte 4096");
  EXPECT_EQ(e.message(), "truncated packet");
  EXPECT_EQ(e.file(), "rec.aedat4");
  EXPECT_EQ(e.byte_offset(), 4096u);
}

TEST(Error, WithoutFileOrOffset) {
  const IoError e("cannot open");
  EXPECT_STREQ(e.what(), "cannot open");
  EXPECT_FALSE(e.byte_offset().has_value());
}

TEST(Error, ConfigErrorNamesKey) {
  const ConfigError e("fx", "must be > 0", "cam.yaml");
  EXPECT_EQ(e.key(), "fx");
  EXPECT_STREQ(e.what(), "cam.yaml: 'fx': must be > 0");
}

TEST(Error, HierarchyIsCatchableAsBase) {
  EXPECT_THROW(throw FormatError("x"), Error);
  EXPECT_THROW(throw ConfigError("k", "x"), Error);
  EXPECT_THROW(throw IoError("x"), std::runtime_error);
}

}  // namespace
}  // namespace evmocap
