// The budget of allocation_budget.h and the replaced global operator new/delete that keep it.
// Outside a budget they are malloc/free plus one thread-local flag test: the default
// behaviour (new_handler loop, std::bad_alloc) is kept. Aligned and nothrow forms are left to
// the standard library (its nothrow new calls this operator new).
#include "pyrolight/cpp/allocation_budget.h"

#include <malloc.h>

#include <cstdio>
#include <cstdlib>

namespace pyrolight {
namespace vdb {
namespace {

struct Budget {
    bool active;
    std::int64_t live;
    std::uint64_t single;
    std::uint64_t limit;
};
// Constant-initialised and trivially destructible: safe to read from operator new at any time.
thread_local Budget t_budget = {false, 0, 0, 0};

void* budgeted_new(std::size_t n) {
    Budget& b = t_budget;
    if (b.active) {
        const std::uint64_t held = b.live > 0 ? std::uint64_t(b.live) : 0;
        if (n > b.single) throw BudgetExceeded(n, held, b.single, true);
        if (held + n > b.limit) throw BudgetExceeded(n, held, b.limit, false);
    }
    for (;;) {
        if (void* p = std::malloc(n ? n : 1)) {
            if (b.active) b.live += std::int64_t(malloc_usable_size(p));
            return p;
        }
        std::new_handler handler = std::get_new_handler();
        if (!handler) throw std::bad_alloc();
        handler();
    }
}

void budgeted_delete(void* p) noexcept {
    if (!p) return;
    Budget& b = t_budget;
    if (b.active) b.live -= std::int64_t(malloc_usable_size(p));
    std::free(p);
}

}  // namespace

BudgetExceeded::BudgetExceeded(std::size_t asked, std::uint64_t held, std::uint64_t limit, bool single) {
    if (single) {
        std::snprintf(message_, sizeof message_,
                      "the file claims a block of %zu bytes, more than a file of its size can hold (%llu)", asked,
                      static_cast<unsigned long long>(limit));
    } else {
        std::snprintf(message_, sizeof message_,
                      "the file's claims need more than %llu bytes of memory (%llu held, %zu more asked): "
                      "more than a file of its size can hold",
                      static_cast<unsigned long long>(limit), static_cast<unsigned long long>(held), asked);
    }
}

AllocationBudget::AllocationBudget(std::uint64_t file_size) {
    Budget& b = t_budget;
    was_active_ = b.active;
    was_live_ = b.live;
    was_single_ = b.single;
    was_limit_ = b.limit;
    b.active = true;
    b.live = 0;
    b.single = file_size + kSingleSlack;
    b.limit = kLiveBase + kLiveRatio * file_size;
}

AllocationBudget::~AllocationBudget() {
    Budget& b = t_budget;
    b.active = was_active_;
    b.live = was_live_;
    b.single = was_single_;
    b.limit = was_limit_;
}

}  // namespace vdb
}  // namespace pyrolight

void* operator new(std::size_t n) { return pyrolight::vdb::budgeted_new(n); }
void* operator new[](std::size_t n) { return pyrolight::vdb::budgeted_new(n); }
void operator delete(void* p) noexcept { pyrolight::vdb::budgeted_delete(p); }
void operator delete[](void* p) noexcept { pyrolight::vdb::budgeted_delete(p); }
void operator delete(void* p, std::size_t) noexcept { pyrolight::vdb::budgeted_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { pyrolight::vdb::budgeted_delete(p); }
