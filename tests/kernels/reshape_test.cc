// reshape reference kernels and the reference table (names, domains, workspace).
#include <gtest/gtest.h>

#include <string>

#include "deeptam/ops.h"
#include "lib/kernels/reference_kernels.h"
#include "support/kernel_test_util.h"

namespace deeptam {
namespace {

TEST(ReshapeTest, CopiesInLogicalOrder) {
  const KernelEntry& k = test::reference_entry(OpType::kReshape, KernelDomain::kF32);
  EXPECT_STREQ(k.name, "reshape_f32_reference");
  // [1, 1, 1, 6] with padding -> [1, 2, 3, 1] with pixel stride 2.
  test::HostTensor x(DType::kF32, 1, 1, 1, 6, 8), y(DType::kF32, 1, 2, 3, 1, 2);
  x.assign<float>({1, 2, 3, 4, 5, 6});
  test::CallBuilder cb;
  cb.in(x).out(y);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  EXPECT_EQ(y.to_vector<float>(), (std::vector<float>{1, 2, 3, 4, 5, 6}));
  EXPECT_TRUE(y.canaries_intact());
}

TEST(ReshapeTest, AliasedDenseIsNoOpAndS32Allowed) {
  const KernelEntry& k = test::reference_entry(OpType::kReshape, KernelDomain::kS8);
  EXPECT_STREQ(k.name, "reshape_s8_reference");
  test::HostTensor x(DType::kS32, 1, 2, 2, 3);
  x.assign<int32_t>({0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11});
  TensorView y = x.view();
  y.h = 1;
  y.w = 1;
  y.c = 12;
  y.pixel_stride = 12;
  test::CallBuilder cb;
  cb.in(x);
  cb.outputs.push_back(y);
  ASSERT_EQ(k.run(cb.call()), Status::kOk);
  EXPECT_EQ(x.to_vector<int32_t>(), (std::vector<int32_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}));
  test::HostTensor z(DType::kS32, 1, 1, 1, 11);
  cb.outputs[0] = z.view();
  EXPECT_FALSE(k.supports(cb.call()));  // element count differs
}

TEST(ReferenceKernelsTest, TableCoversEveryOpAndDomain) {
  for (int op = 1; op < static_cast<int>(OpType::kCount); ++op) {
    const OpType t = static_cast<OpType>(op);
    for (KernelDomain d : {KernelDomain::kS8, KernelDomain::kF32}) {
      const KernelList list = reference_kernels(t, d);
      const bool f32_only_missing =
          d == KernelDomain::kF32 && (t == OpType::kQuantize || t == OpType::kDequantize);
      if (f32_only_missing) {
        EXPECT_EQ(list.count, 0) << op_type_name(t);
        continue;
      }
      ASSERT_EQ(list.count, 1) << op_type_name(t);
      const KernelEntry& e = list.entries[0];
      EXPECT_EQ(e.isa, Isa::kReference);
      ASSERT_NE(e.supports, nullptr);
      ASSERT_NE(e.workspace, nullptr);
      ASSERT_NE(e.run, nullptr);
      const std::string expected_prefix =
          std::string(op_type_name(t)) + "_" + (d == KernelDomain::kF32 ? "f32" : "s8");
      EXPECT_EQ(std::string(e.name), expected_prefix + "_reference");
      const KernelCall empty;
      EXPECT_FALSE(e.supports(empty)) << e.name;
      EXPECT_EQ(e.workspace(empty), 0u);
      EXPECT_EQ(e.run(empty), Status::kInvalidArgument) << e.name;
    }
  }
  EXPECT_EQ(reference_kernels(OpType::kInvalid, KernelDomain::kS8).count, 0);
  EXPECT_EQ(reference_kernels(OpType::kCount, KernelDomain::kF32).count, 0);
}

TEST(ReferenceKernelsTest, DomainRule) {
  test::HostTensor f(DType::kF32, 1, 1, 1, 1), s(DType::kS8, 1, 1, 1, 1);
  test::CallBuilder a, b, c;
  a.in(f).out(f);
  b.in(f).out(s);
  c.in(s).out(f);
  EXPECT_EQ(kernel_domain(a.call()), KernelDomain::kF32);
  EXPECT_EQ(kernel_domain(b.call()), KernelDomain::kS8);  // quantize
  EXPECT_EQ(kernel_domain(c.call()), KernelDomain::kS8);  // dequantize, s8 -> f32 heads
}

}  // namespace
}  // namespace deeptam
