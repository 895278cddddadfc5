!> tree: a balanced binary (k-d) tree over the particles, used for neighbour search and
!! for the self-gravity walk.
!!
!! Construction: each node holding more than leaf_size particles is cut in two halves of
!! floor(c/2) and ceil(c/2) particles at the median of the coordinate along the longest
!! side of its bounding box (quickselect, O(c)), so the tree is balanced whatever the
!! particle distribution and the build costs O(N log N). Because the shape of the tree
!! depends only on the counts, every node index is known in advance: nodes are numbered
!! depth first (left child = i+1, right child = next(i+1)), subtrees are built as
!! independent OpenMP tasks, and walks are stackless (open: i+1, skip: next(i)).
!!
!! Particle order: the tree holds no copy of the particles; the caller keeps them in tree
!! order (leaves are contiguous ranges first(i):last(i), so walks read memory
!! sequentially). tree_build leaves in order(k) the index of the particle that slot k is
!! to hold; the caller permutes its particle arrays by it (sorting.f90 permute;
!! tree_build_sorted does it for positions, masses and h) and calls tree_refresh. From
!! then on slot = particle index: every walk takes the tree-ordered positions, masses and
!! h as arguments and returns particle indices. (The engine keeps its arrays in tree
!! order and takes order out of the tree once it has permuted them, tree_take_order, so
!! that no per-particle array of the tree outlives the build; the f2py bindings sort
!! copies and return results in the caller's order.)
!!
!! Walks: tree_walk is the one traversal, from a box (a leaf for group walks, a point for
!! point queries): neighbour walks collect the leaves in range, gravity walks also the
!! nodes accepted by the opening criterion and the opened leaves beyond softening range.
!! Its result (tree_nodes_t) carries the node data the pair loops need, and
!! tree_nodes_near filters it per particle; the components of tree_t are private, so
!! density, hydro, gravity and the limiter see the tree only through these and the
!! accessors (tree_size, tree_order, tree_leaf_count, tree_leaf_info).
!!
!! Node data (refreshed from current positions, masses and h by tree_refresh, without
!! re-sorting): tight bounding box, mass, centre of mass, traceless quadrupole
!! Q_ij = sum m (3 d_i d_j - d^2 delta_ij) about the centre of mass (xx,yy,zz,xy,xz,yz),
!! rmax = a bound on the distance from the centre of mass to any particle of the node,
!! hmax = the largest h in the node.
!!
!! References: Bentley (1975, CACM 18, 509) k-d trees; Barnes (1990, JCP 87, 161) group
!! walks; Gafton & Rosswog (2011, MNRAS 418, 770) and Price et al. (2018, PASA 35, e031)
!! for the use of such trees in SPH.
module tree
   use kinds, only: dp, sp
   use kernel, only: kernel_radius
   use sorting, only: permute
   implicit none
   private

   integer, parameter, public :: leaf_size_default = 16
   !> below this many particles a subtree is built serially rather than as a task
   integer, parameter :: task_threshold = 8192

   !> the tree; its components are private: other modules use the accessors and tree_walk
   type, public :: tree_t
      private
      integer :: n = 0                       !< number of particles
      integer :: nnode = 0                   !< number of nodes; node 1 is the root
      integer :: nleaf = 0                   !< number of leaves
      integer :: leaf_size = leaf_size_default
      integer, allocatable :: order(:)       !< order(k): index before the last build's sort of slot k
      integer, allocatable :: first(:), last(:), next(:)  !< (nnode) slot range, skip pointer
      integer, allocatable :: leaves(:)      !< (nleaf) node index of each leaf, depth first
      real(dp), allocatable :: lo(:, :), hi(:, :)   !< (3,nnode) tight bounding box
      real(dp), allocatable :: com(:, :)     !< (3,nnode) centre of mass
      real(dp), allocatable :: mass(:)       !< (nnode) mass
      !> (6,nnode) traceless quadrupole about com, formed in double precision and held in
      !! single (kinds.f90 sp): it enters only the far field's quadrupole term
      real(sp), allocatable :: quad(:, :)
      real(dp), allocatable :: rmax(:)       !< (nnode) bound on |x - com| over the node
      real(dp), allocatable :: hmax(:)       !< (nnode) largest h in the node
   end type tree_t

   !> nodes found by tree_walk, with the node data that the loops over them need (one
   !! per thread, grown on demand and kept between walks). Entry j: slots first(j):last(j),
   !! bounding box lo(:,j), hi(:,j), largest h hmax(j) (near, far: first and last only).
   !! Gravity walks: accepted nodes carry moments(j,:) = centre of mass (1:3), mass (4),
   !! traceless quadrupole (5:10: xx, yy, zz, xy, xz, yz), by column for the vectorised
   !! sums; near leaves carry com(:,j), mass(j), quad(:,j) and rmax(j), the bound on the
   !! distance from the centre of mass
   type, public :: tree_nodes_t
      integer :: count = 0
      integer, allocatable :: first(:), last(:)
      real(dp), allocatable :: lo(:, :), hi(:, :), hmax(:)
      real(dp), allocatable :: moments(:, :), rmax(:)
      real(dp), allocatable :: com(:, :), mass(:), quad(:, :)
   end type tree_nodes_t

   !> smallest capacity of the per-particle index lists of tree_nodes_near
   integer, parameter :: nodes_initial_capacity = 64
   !> columns of tree_nodes_t%moments
   integer, parameter :: n_moments = 10

   public :: tree_build, tree_build_sorted, tree_refresh, tree_update_h, tree_free, tree_neighbours
   public :: tree_walk, tree_nodes_near, tree_leaf_count, tree_leaf_info, tree_size, tree_order, tree_take_order
   public :: tree_is_leaf, tree_memory_bytes

contains

   !> number of nodes of a subtree holding c particles
   pure recursive function node_count(c, leaf_size) result(k)
      integer, intent(in) :: c, leaf_size
      integer :: k
      if (c <= leaf_size) then
         k = 1
      else if (mod(c, 2) == 0) then
         k = 1 + 2*node_count(c/2, leaf_size)
      else
         k = 1 + node_count(c/2, leaf_size) + node_count(c - c/2, leaf_size)
      end if
   end function node_count

   pure logical function tree_is_leaf(t, i)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: i
      tree_is_leaf = t%next(i) == i + 1
   end function tree_is_leaf

   !> Build the tree's shape over pos(3,n) (any order) and set t%order: slot k is to take
   !! the particle now at index order(k). The node data are not set: permute the particle
   !! arrays by t%order (sorting.f90 permute, particles.f90 particles_permute), then call
   !! tree_refresh with them (or use tree_build_sorted, which does all three).
   !! ierr = 1 when n < 1 or leaf_size < 1, 2 when a coordinate is not finite.
   subroutine tree_build(t, n, pos, ierr, leaf_size)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: n
      real(dp), intent(in) :: pos(3, n)
      integer, intent(out) :: ierr
      integer, intent(in), optional :: leaf_size
      integer :: i, k
      ierr = 0
      if (present(leaf_size)) t%leaf_size = leaf_size
      if (n < 1 .or. t%leaf_size < 1) then
         ierr = 1
         return
      end if
      do i = 1, n
         if (.not. (abs(pos(1, i)) <= huge(1.0_dp) .and. abs(pos(2, i)) <= huge(1.0_dp) &
                    .and. abs(pos(3, i)) <= huge(1.0_dp))) then
            ierr = 2
            return
         end if
      end do
      call allocate_tree(t, n)
      do i = 1, n
         t%order(i) = i
      end do
      !$omp parallel
      !$omp single
      call build_node(t, pos, 1, 1, n)
      !$omp end single
      !$omp end parallel
      k = 0
      do i = 1, t%nnode
         if (t%next(i) == i + 1) then
            k = k + 1
            t%leaves(k) = i
         end if
      end do
   end subroutine tree_build

   !> tree_build, then pos, mass and h sorted into tree order in place and the node data
   !! set from them (h may be zero for a tree used only for neighbour search by radius or
   !! unsoftened gravity); the caller permutes any other particle arrays by t%order.
   !! ierr as tree_build (nothing is sorted then).
   subroutine tree_build_sorted(t, n, pos, mass, h, ierr, leaf_size)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: n
      real(dp), intent(inout) :: pos(3, n), mass(n), h(n)
      integer, intent(out) :: ierr
      integer, intent(in), optional :: leaf_size
      call tree_build(t, n, pos, ierr, leaf_size)
      if (ierr /= 0) return
      call permute(pos, t%order)
      call permute(mass, t%order)
      call permute(h, t%order)
      call tree_refresh(t, n, pos, mass, h)
   end subroutine tree_build_sorted

   subroutine allocate_tree(t, n)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: n
      integer :: nnode, nleaf, c
      nnode = node_count(n, t%leaf_size)
      nleaf = (nnode + 1)/2
      if (allocated(t%order)) then
         if (size(t%order) /= n) deallocate (t%order)
      end if
      if (.not. allocated(t%order)) allocate (t%order(n))
      if (t%n /= n .or. t%nnode /= nnode) then
         if (allocated(t%first)) deallocate (t%first, t%last, t%next, t%leaves)
         if (allocated(t%lo)) deallocate (t%lo, t%hi, t%com, t%mass, t%quad, t%rmax, t%hmax)
         allocate (t%first(nnode), t%last(nnode), t%next(nnode), t%leaves(nleaf))
         allocate (t%lo(3, nnode), t%hi(3, nnode), t%com(3, nnode), t%mass(nnode))
         allocate (t%quad(6, nnode), t%rmax(nnode), t%hmax(nnode))
      end if
      c = t%leaf_size
      t%n = n
      t%nnode = nnode
      t%nleaf = nleaf
      t%leaf_size = c
   end subroutine allocate_tree

   subroutine tree_free(t)
      type(tree_t), intent(inout) :: t
      if (allocated(t%order)) deallocate (t%order)
      if (allocated(t%first)) deallocate (t%first, t%last, t%next, t%leaves)
      if (allocated(t%lo)) deallocate (t%lo, t%hi, t%com, t%mass, t%quad, t%rmax, t%hmax)
      t%n = 0
      t%nnode = 0
      t%nleaf = 0
   end subroutine tree_free

   !> node `node` holds slots lo:hi; split at the median of the longest box side
   recursive subroutine build_node(t, pos, node, lo, hi)
      type(tree_t), intent(inout) :: t
      real(dp), intent(in) :: pos(:, :)
      integer, intent(in) :: node, lo, hi
      integer :: c, mid, axis, k, left, right
      real(dp) :: bl(3), bh(3), x(3)
      c = hi - lo + 1
      t%first(node) = lo
      t%last(node) = hi
      t%next(node) = node + node_count(c, t%leaf_size)
      if (c <= t%leaf_size) return
      bl = pos(:, t%order(lo))
      bh = bl
      do k = lo + 1, hi
         x = pos(:, t%order(k))
         bl = min(bl, x)
         bh = max(bh, x)
      end do
      axis = maxloc(bh - bl, dim=1)
      mid = lo + c/2 - 1
      call select_kth(t%order, lo, hi, mid, pos, axis)
      left = node + 1
      right = left + node_count(c/2, t%leaf_size)
      if (c > task_threshold) then
         !$omp task default(shared) firstprivate(left, lo, mid)
         call build_node(t, pos, left, lo, mid)
         !$omp end task
         !$omp task default(shared) firstprivate(right, mid, hi)
         call build_node(t, pos, right, mid + 1, hi)
         !$omp end task
         !$omp taskwait
      else
         call build_node(t, pos, left, lo, mid)
         call build_node(t, pos, right, mid + 1, hi)
      end if
   end subroutine build_node

   !> Wirth's selection: permute order(lo:hi) so that the key pos(axis, order(k)) is the
   !! k-th smallest, keys in lo:k-1 are <= it and keys in k+1:hi are >= it
   subroutine select_kth(order, lo, hi, k, pos, axis)
      integer, intent(inout) :: order(:)
      integer, intent(in) :: lo, hi, k, axis
      real(dp), intent(in) :: pos(:, :)
      integer :: l, r, i, j, tmp
      real(dp) :: pivot
      l = lo
      r = hi
      do while (l < r)
         pivot = pos(axis, order(k))
         i = l
         j = r
         do
            do while (pos(axis, order(i)) < pivot)
               i = i + 1
            end do
            do while (pivot < pos(axis, order(j)))
               j = j - 1
            end do
            if (i <= j) then
               tmp = order(i)
               order(i) = order(j)
               order(j) = tmp
               i = i + 1
               j = j - 1
            end if
            if (i > j) exit
         end do
         if (j < k) l = i
         if (k < i) r = j
      end do
   end subroutine select_kth

   !> Recompute every node's box, moments, rmax and hmax from the (tree-ordered)
   !! positions, masses and h, keeping the particle order of the last tree_build. Cheap
   !! (O(N)); valid for any positions, but the tree is only efficient while particles
   !! have not moved far from where it was built.
   subroutine tree_refresh(t, n, pos, mass, h)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: n
      real(dp), intent(in) :: pos(3, n), mass(n), h(n)
      integer :: i, il
      !$omp parallel do schedule(static)
      do il = 1, t%nleaf
         call leaf_moments(t, t%leaves(il), pos, mass, h)
      end do
      !$omp end parallel do
      do i = t%nnode, 1, -1
         if (t%next(i) /= i + 1) call combine_children(t, i)
      end do
   end subroutine tree_refresh

   !> Update the nodes' hmax only, from the (tree-ordered) smoothing lengths h
   subroutine tree_update_h(t, n, h)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: n
      real(dp), intent(in) :: h(n)
      integer :: i, il
      !$omp parallel do schedule(static) private(i)
      do il = 1, t%nleaf
         i = t%leaves(il)
         t%hmax(i) = maxval(h(t%first(i):t%last(i)))
      end do
      !$omp end parallel do
      do i = t%nnode, 1, -1
         if (t%next(i) /= i + 1) t%hmax(i) = max(t%hmax(i + 1), t%hmax(t%next(i + 1)))
      end do
   end subroutine tree_update_h

   subroutine leaf_moments(t, i, pos, mass, h)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: i
      real(dp), intent(in) :: pos(:, :), mass(:), h(:)
      integer :: k
      real(dp) :: m, mtot, c(3), d(3), d2, q(6), r2max, bl(3), bh(3), hm
      mtot = 0.0_dp
      c = 0.0_dp
      bl = pos(:, t%first(i))
      bh = bl
      hm = 0.0_dp
      do k = t%first(i), t%last(i)
         m = mass(k)
         mtot = mtot + m
         c = c + m*pos(:, k)
         bl = min(bl, pos(:, k))
         bh = max(bh, pos(:, k))
         hm = max(hm, h(k))
      end do
      if (mtot > 0.0_dp) then
         c = c/mtot
      else
         c = 0.5_dp*(bl + bh)
      end if
      q = 0.0_dp
      r2max = 0.0_dp
      do k = t%first(i), t%last(i)
         m = mass(k)
         d = pos(:, k) - c
         d2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
         r2max = max(r2max, d2)
         q(1) = q(1) + m*(3.0_dp*d(1)*d(1) - d2)
         q(2) = q(2) + m*(3.0_dp*d(2)*d(2) - d2)
         q(3) = q(3) + m*(3.0_dp*d(3)*d(3) - d2)
         q(4) = q(4) + m*3.0_dp*d(1)*d(2)
         q(5) = q(5) + m*3.0_dp*d(1)*d(3)
         q(6) = q(6) + m*3.0_dp*d(2)*d(3)
      end do
      t%mass(i) = mtot
      t%com(:, i) = c
      t%quad(:, i) = real(q, sp)
      t%rmax(i) = sqrt(r2max)
      t%lo(:, i) = bl
      t%hi(:, i) = bh
      t%hmax(i) = hm
   end subroutine leaf_moments

   !> parent moments from its two children (parallel-axis theorem)
   subroutine combine_children(t, i)
      type(tree_t), intent(inout) :: t
      integer, intent(in) :: i
      integer :: ch(2), j, c
      real(dp) :: mtot, com(3), d(3), d2, q(6), m, r, corner(3)
      ch(1) = i + 1
      ch(2) = t%next(i + 1)
      mtot = t%mass(ch(1)) + t%mass(ch(2))
      if (mtot > 0.0_dp) then
         com = (t%mass(ch(1))*t%com(:, ch(1)) + t%mass(ch(2))*t%com(:, ch(2)))/mtot
      else
         com = 0.5_dp*(t%com(:, ch(1)) + t%com(:, ch(2)))
      end if
      q = 0.0_dp
      r = 0.0_dp
      do j = 1, 2
         c = ch(j)
         m = t%mass(c)
         d = t%com(:, c) - com
         d2 = d(1)*d(1) + d(2)*d(2) + d(3)*d(3)
         q(1) = q(1) + t%quad(1, c) + m*(3.0_dp*d(1)*d(1) - d2)
         q(2) = q(2) + t%quad(2, c) + m*(3.0_dp*d(2)*d(2) - d2)
         q(3) = q(3) + t%quad(3, c) + m*(3.0_dp*d(3)*d(3) - d2)
         q(4) = q(4) + t%quad(4, c) + m*3.0_dp*d(1)*d(2)
         q(5) = q(5) + t%quad(5, c) + m*3.0_dp*d(1)*d(3)
         q(6) = q(6) + t%quad(6, c) + m*3.0_dp*d(2)*d(3)
         r = max(r, sqrt(d2) + t%rmax(c))
      end do
      t%lo(:, i) = min(t%lo(:, ch(1)), t%lo(:, ch(2)))
      t%hi(:, i) = max(t%hi(:, ch(1)), t%hi(:, ch(2)))
      ! the farthest box corner also bounds the distance; keep the tighter bound
      corner = max(abs(t%hi(:, i) - com), abs(com - t%lo(:, i)))
      t%rmax(i) = min(r, sqrt(corner(1)**2 + corner(2)**2 + corner(3)**2))
      t%mass(i) = mtot
      t%com(:, i) = com
      t%quad(:, i) = real(q, sp)
      t%hmax(i) = max(t%hmax(ch(1)), t%hmax(ch(2)))
   end subroutine combine_children

   !> number of particles the tree was built over
   pure integer function tree_size(t)
      type(tree_t), intent(in) :: t
      tree_size = t%n
   end function tree_size

   !> order(k): the index, before the last tree_build, of the particle now in slot k
   pure function tree_order(t) result(order)
      type(tree_t), intent(in) :: t
      integer, allocatable :: order(:)
      order = t%order
   end function tree_order

   !> the order of the last tree_build (as tree_order), moved out of the tree: the engine
   !! permutes its particles by it once and drops it, so the tree holds no per-particle
   !! array between builds (tree_order is not available again until the next build)
   subroutine tree_take_order(t, order)
      type(tree_t), intent(inout) :: t
      integer, allocatable, intent(out) :: order(:)
      call move_alloc(t%order, order)
   end subroutine tree_take_order

   !> number of leaves (the groups of the walks), numbered 1.. depth first
   pure integer function tree_leaf_count(t)
      type(tree_t), intent(in) :: t
      tree_leaf_count = t%nleaf
   end function tree_leaf_count

   !> leaf il (1..tree_leaf_count): its slots first:last, bounding box and largest h
   pure subroutine tree_leaf_info(t, il, first, last, lo, hi, hmax)
      type(tree_t), intent(in) :: t
      integer, intent(in) :: il
      integer, intent(out) :: first, last
      real(dp), intent(out) :: lo(3), hi(3), hmax
      integer :: i
      i = t%leaves(il)
      first = t%first(i)
      last = t%last(i)
      lo = t%lo(:, i)
      hi = t%hi(:, i)
      hmax = t%hmax(i)
   end subroutine tree_leaf_info

   !> The one walk of the tree (stackless, depth first), from a box lo:hi (a leaf's box
   !! for group walks, lo = hi = x for a point). A node is in range when its box lies
   !! closer than r to the box, r = radius, or max(radius, kernel_radius hmax(node)) when
   !! symmetric (gather-scatter pair loops); the leaves in range go to near.
   !! Neighbour walks (theta absent) skip the nodes out of range. Gravity walks (theta,
   !! accepted and far present) test those by the opening criterion
   !! rmax(node) < theta d, d = distance from the node's centre of mass to the box:
   !! accepted nodes go to accepted and are not opened, the others are opened and their
   !! leaves go to far. Entries are in walk order; near and far carry moments in gravity
   !! walks. Thread safe (reads the tree only).
   subroutine tree_walk(t, lo, hi, radius, symmetric, near, theta, accepted, far)
      type(tree_t), intent(in) :: t
      real(dp), intent(in) :: lo(3), hi(3), radius
      logical, intent(in) :: symmetric
      type(tree_nodes_t), intent(inout) :: near
      real(dp), intent(in), optional :: theta
      type(tree_nodes_t), intent(inout), optional :: accepted, far
      integer :: i, j
      real(dp) :: g(3), d2, r, theta2
      logical :: gravity
      gravity = present(theta) .and. present(accepted) .and. present(far)
      ! room for every leaf (near, far) and every node (accepted): no test in the walk
      call reserve(near, t%nleaf)
      near%count = 0
      theta2 = 0.0_dp
      if (gravity) then
         call reserve(accepted, t%nnode)
         call reserve(far, t%nleaf)
         accepted%count = 0
         far%count = 0
         theta2 = theta*theta
      end if
      i = 1
      do while (i <= t%nnode)
         g = max(0.0_dp, t%lo(:, i) - hi, lo - t%hi(:, i))
         d2 = g(1)*g(1) + g(2)*g(2) + g(3)*g(3)
         r = radius
         if (symmetric) r = max(radius, kernel_radius*t%hmax(i))
         if (d2 < r*r) then
            if (t%next(i) == i + 1) then
               j = near%count + 1
               near%count = j
               near%first(j) = t%first(i)
               near%last(j) = t%last(i)
               near%lo(:, j) = t%lo(:, i)
               near%hi(:, j) = t%hi(:, i)
               near%hmax(j) = t%hmax(i)
               if (gravity) then
                  near%com(:, j) = t%com(:, i)
                  near%mass(j) = t%mass(i)
                  near%quad(:, j) = t%quad(:, i)
                  near%rmax(j) = t%rmax(i)
               end if
            end if
            i = i + 1
         else if (gravity) then
            g = max(0.0_dp, lo - t%com(:, i), t%com(:, i) - hi)
            if (t%rmax(i)**2 < theta2*(g(1)*g(1) + g(2)*g(2) + g(3)*g(3))) then
               j = accepted%count + 1
               accepted%count = j
               accepted%moments(j, 1:3) = t%com(:, i)
               accepted%moments(j, 4) = t%mass(i)
               accepted%moments(j, 5:10) = t%quad(:, i)
               i = t%next(i)
            else
               if (t%next(i) == i + 1) then
                  j = far%count + 1
                  far%count = j
                  far%first(j) = t%first(i)
                  far%last(j) = t%last(i)
               end if
               i = i + 1
            end if
         else
            i = t%next(i)
         end if
      end do
   end subroutine tree_walk


   !> grow a node list to capacity cap (at least), keeping its entries
   subroutine reserve(nodes, cap)
      type(tree_nodes_t), intent(inout) :: nodes
      integer, intent(in) :: cap
      type(tree_nodes_t) :: grown
      integer :: c
      if (allocated(nodes%first)) then
         if (size(nodes%first) >= cap) return
      end if
      allocate (grown%first(cap), grown%last(cap), grown%lo(3, cap), grown%hi(3, cap), grown%hmax(cap))
      allocate (grown%moments(cap, n_moments), grown%rmax(cap))
      allocate (grown%com(3, cap), grown%mass(cap), grown%quad(6, cap))
      c = 0
      if (allocated(nodes%first)) c = nodes%count
      if (c > 0) then
         grown%first(1:c) = nodes%first(1:c)
         grown%last(1:c) = nodes%last(1:c)
         grown%lo(:, 1:c) = nodes%lo(:, 1:c)
         grown%hi(:, 1:c) = nodes%hi(:, 1:c)
         grown%hmax(1:c) = nodes%hmax(1:c)
         grown%moments(1:c, :) = nodes%moments(1:c, :)
         grown%rmax(1:c) = nodes%rmax(1:c)
         grown%com(:, 1:c) = nodes%com(:, 1:c)
         grown%mass(1:c) = nodes%mass(1:c)
         grown%quad(:, 1:c) = nodes%quad(:, 1:c)
      end if
      grown%count = c
      call move_alloc(grown%first, nodes%first)
      call move_alloc(grown%last, nodes%last)
      call move_alloc(grown%lo, nodes%lo)
      call move_alloc(grown%hi, nodes%hi)
      call move_alloc(grown%hmax, nodes%hmax)
      call move_alloc(grown%moments, nodes%moments)
      call move_alloc(grown%rmax, nodes%rmax)
      call move_alloc(grown%com, nodes%com)
      call move_alloc(grown%mass, nodes%mass)
      call move_alloc(grown%quad, nodes%quad)
   end subroutine reserve

   !> The entries of a node list whose box lies closer than r to the point x (r as in
   !! tree_walk), as indices into the list in sub(1:nsub), in list order; sub is grown
   !! as needed. The per-particle filter of the pair loops over a group's leaves.
   subroutine tree_nodes_near(nodes, x, radius, symmetric, sub, nsub)
      type(tree_nodes_t), intent(in) :: nodes
      real(dp), intent(in) :: x(3), radius
      logical, intent(in) :: symmetric
      integer, allocatable, intent(inout) :: sub(:)
      integer, intent(out) :: nsub
      integer :: j
      real(dp) :: g(3), r
      ! one slot more than entries: every entry is written at nsub + 1 and kept by
      ! advancing nsub, which the compiler makes branch-free (the test is unpredictable)
      if (.not. allocated(sub)) allocate (sub(max(nodes%count + 1, nodes_initial_capacity)))
      if (size(sub) < nodes%count + 1) then
         deallocate (sub)
         allocate (sub(2*nodes%count + 1))
      end if
      nsub = 0
      do j = 1, nodes%count
         g = max(0.0_dp, nodes%lo(:, j) - x, x - nodes%hi(:, j))
         r = radius
         if (symmetric) r = max(radius, kernel_radius*nodes%hmax(j))
         sub(nsub + 1) = j
         nsub = nsub + merge(1, 0, g(1)*g(1) + g(2)*g(2) + g(3)*g(3) < r*r)
      end do
   end subroutine tree_nodes_near

   !> All particles j with |pos_j - x|^2 < radius^2 (pos in tree order), as indices in
   !! list(1:nfound). Thread safe (reads the tree only). If more than nmax are found, list
   !! holds the first nmax, nfound is the true count and ierr = 1.
   subroutine tree_neighbours(t, pos, x, radius, nmax, list, nfound, ierr)
      type(tree_t), intent(in) :: t
      real(dp), intent(in) :: pos(:, :), x(3), radius
      integer, intent(in) :: nmax
      integer, intent(out) :: list(nmax), nfound, ierr
      type(tree_nodes_t) :: leaves
      integer :: j, k
      real(dp) :: r2, dx(3)
      r2 = radius*radius
      nfound = 0
      ierr = 0
      call tree_walk(t, x, x, radius, .false., leaves)
      do j = 1, leaves%count
         do k = leaves%first(j), leaves%last(j)
            dx = pos(:, k) - x
            if (dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3) < r2) then
               nfound = nfound + 1
               if (nfound <= nmax) list(nfound) = k
            end if
         end do
      end do
      if (nfound > nmax) ierr = 1
   end subroutine tree_neighbours

   !> bytes held by the tree: per node first, last, next, 12 double reals (lo, hi, com,
   !! mass, rmax, hmax) and 6 single (quad), per leaf its index, and order while the tree
   !! holds it
   pure function tree_memory_bytes(t) result(b)
      type(tree_t), intent(in) :: t
      integer(8) :: b
      b = int(t%nnode, 8)*(3*4 + 12*8 + 6*4) + int(t%nleaf, 8)*4
      if (allocated(t%order)) b = b + int(size(t%order), 8)*4
   end function tree_memory_bytes

end module tree
