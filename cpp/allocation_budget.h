// AllocationBudget: a bound on the memory the shim's own thread may hold in C++ (OpenVDB's
// reader included) while it reads one file, set from the file's size, so that a corrupt length
// or count in a cache ("this string is 2 GB", "this grid has 4e9 nodes") is a clear error after
// a few milliseconds instead of gigabytes of zero-filled memory and std::bad_alloc seconds later.
// It counts the global operator new/delete (replaced in allocation_budget.cc) on the thread
// that holds the budget and nothing else: Rust's allocator, other threads and OpenVDB's helper
// threads are untouched. This header must not include OpenVDB.
#pragma once
#include <cstddef>
#include <cstdint>
#include <new>

namespace pyrolight {
namespace vdb {

// Thrown by operator new on the budget's thread when an allocation would exceed it. `what()`
// says what was asked and what the file allows; it allocates nothing.
class BudgetExceeded : public std::bad_alloc {
public:
    BudgetExceeded(std::size_t asked, std::uint64_t held, std::uint64_t limit, bool single);
    const char* what() const noexcept override { return message_; }

private:
    char message_[200];
};

class AllocationBudget {
public:
    // One allocation may be at most the file's size plus kSingleSlack (a file cannot back a
    // longer string or buffer; OpenVDB's largest node table is 256 KiB); all live allocations at
    // most kLiveBase + kLiveRatio x the file's size (deflate's largest ratio is ~1032:1).
    static constexpr std::uint64_t kSingleSlack = 4ull << 20;
    static constexpr std::uint64_t kLiveBase = 64ull << 20;
    static constexpr std::uint64_t kLiveRatio = 1100;

    explicit AllocationBudget(std::uint64_t file_size);
    ~AllocationBudget();
    AllocationBudget(const AllocationBudget&) = delete;
    AllocationBudget& operator=(const AllocationBudget&) = delete;

private:
    bool was_active_;
    std::int64_t was_live_;
    std::uint64_t was_single_, was_limit_;
};

}  // namespace vdb
}  // namespace pyrolight
