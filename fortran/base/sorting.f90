!> sorting: index sorts and in-place permutations of particle arrays.
!!
!! sort_index(keys, order): order such that keys(order) ascends (heap sort, O(n log n),
!! no recursion), for real(dp) or integer(i8) keys (ParticleIDs: sorted as they are,
!! without a real copy of the keys).
!! permute(a, order): a(k) <- a(order(k)) for k = 1..size(order), in place through one
!! scratch array of the size of a (the engine keeps its particle arrays in tree order,
!! tree.f90, and sorts them back by ParticleID before writing them, particles.f90).
module sorting
   use kinds, only: dp, sp, i8, flag_kind
   implicit none
   private

   interface sort_index
      module procedure sort_index_real, sort_index_i8
   end interface sort_index

   interface permute
      module procedure permute_real, permute_real_sp, permute_vec, permute_int, permute_i8, permute_logical
   end interface permute

   public :: sort_index, permute

contains

   subroutine sort_index_real(keys, order)
      real(dp), intent(in) :: keys(:)
      integer, intent(out) :: order(:)
      integer :: n, k, tmp, last
      n = size(keys)
      order = [(k, k=1, n)]
      do k = n/2, 1, -1
         call sift(k, n)
      end do
      do last = n, 2, -1
         tmp = order(1); order(1) = order(last); order(last) = tmp
         call sift(1, last - 1)
      end do
   contains
      subroutine sift(start, finish)
         integer, intent(in) :: start, finish
         integer :: root, child
         root = start
         do
            child = 2*root
            if (child > finish) exit
            if (child < finish) then
               if (keys(order(child + 1)) > keys(order(child))) child = child + 1
            end if
            if (keys(order(root)) >= keys(order(child))) exit
            tmp = order(root); order(root) = order(child); order(child) = tmp
            root = child
         end do
      end subroutine sift
   end subroutine sort_index_real

   subroutine sort_index_i8(keys, order)
      integer(i8), intent(in) :: keys(:)
      integer, intent(out) :: order(:)
      integer :: n, k, tmp, last
      n = size(keys)
      order = [(k, k=1, n)]
      do k = n/2, 1, -1
         call sift(k, n)
      end do
      do last = n, 2, -1
         tmp = order(1); order(1) = order(last); order(last) = tmp
         call sift(1, last - 1)
      end do
   contains
      subroutine sift(start, finish)
         integer, intent(in) :: start, finish
         integer :: root, child
         root = start
         do
            child = 2*root
            if (child > finish) exit
            if (child < finish) then
               if (keys(order(child + 1)) > keys(order(child))) child = child + 1
            end if
            if (keys(order(root)) >= keys(order(child))) exit
            tmp = order(root); order(root) = order(child); order(child) = tmp
            root = child
         end do
      end subroutine sift
   end subroutine sort_index_i8

   subroutine permute_real(a, order)
      real(dp), intent(inout) :: a(:)
      integer, intent(in) :: order(:)
      real(dp), allocatable :: tmp(:)
      integer :: k, n
      n = size(order)
      allocate (tmp(n))
      !$omp parallel do schedule(static)
      do k = 1, n
         tmp(k) = a(order(k))
      end do
      !$omp end parallel do
      !$omp parallel do schedule(static)
      do k = 1, n
         a(k) = tmp(k)
      end do
      !$omp end parallel do
   end subroutine permute_real

   subroutine permute_real_sp(a, order)
      real(sp), intent(inout) :: a(:)
      integer, intent(in) :: order(:)
      real(sp), allocatable :: tmp(:)
      integer :: k, n
      n = size(order)
      allocate (tmp(n))
      !$omp parallel do schedule(static)
      do k = 1, n
         tmp(k) = a(order(k))
      end do
      !$omp end parallel do
      !$omp parallel do schedule(static)
      do k = 1, n
         a(k) = tmp(k)
      end do
      !$omp end parallel do
   end subroutine permute_real_sp

   !> columns of a (m, n) array, one row at a time through one scratch row (n values,
   !! not m n: the scratch is a third of a position array's, see particles_permute)
   subroutine permute_vec(a, order)
      real(dp), intent(inout) :: a(:, :)
      integer, intent(in) :: order(:)
      real(dp), allocatable :: tmp(:)
      integer :: k, n, row
      n = size(order)
      allocate (tmp(n))
      do row = 1, size(a, 1)
         !$omp parallel do schedule(static)
         do k = 1, n
            tmp(k) = a(row, order(k))
         end do
         !$omp end parallel do
         !$omp parallel do schedule(static)
         do k = 1, n
            a(row, k) = tmp(k)
         end do
         !$omp end parallel do
      end do
   end subroutine permute_vec

   ! the integer and logical arrays (IDs, levels, flags): a(order) is formed whole
   ! before the assignment (through a compiler temporary)
   subroutine permute_int(a, order)
      integer, intent(inout) :: a(:)
      integer, intent(in) :: order(:)
      a(1:size(order)) = a(order)
   end subroutine permute_int

   subroutine permute_i8(a, order)
      integer(i8), intent(inout) :: a(:)
      integer, intent(in) :: order(:)
      a(1:size(order)) = a(order)
   end subroutine permute_i8

   subroutine permute_logical(a, order)
      logical(flag_kind), intent(inout) :: a(:)
      integer, intent(in) :: order(:)
      a(1:size(order)) = a(order)
   end subroutine permute_logical

end module sorting
