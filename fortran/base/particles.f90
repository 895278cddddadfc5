!> particles: particle storage as a structure of arrays, sized once per run.
!! Positions and velocities are Cartesian-like coordinates of the chosen spacetime
!! (x^i and dx^i/dt). Particles flagged for removal (accretion) are compacted out at
!! synchronisation points; ParticleIDs stay attached to their particle.
!!
!! Order: between outputs the arrays are in the order of the last tree build
!! (particles_permute with tree.f90 tree_order), so that the tree walks read them sequentially;
!! before a snapshot or checkpoint is written they are sorted by ParticleID
!! (particles_sort_by_id), so files list the particles in a stable order.
!!
!! Fields: particle_fields.f90 is the table of every component below (units, files,
!! initial value); allocation, permutation and compaction loop over it through
!! particles_field, the one map from table rows to components.
module particles
   use kinds, only: dp, sp, i8, flag_kind
   use sorting, only: sort_index, permute
   use particle_fields
   implicit none
   private

   type, public :: particles_t
      integer :: n = 0                          !< particles present
      real(dp), allocatable :: pos(:, :)        !< (3, n) position
      real(dp), allocatable :: vel(:, :)        !< (3, n) dx/dt
      real(dp), allocatable :: acc(:, :)        !< (3, n) d^2x/dt^2 at (pos, vel)
      real(dp), allocatable :: mass(:)          !< rest (baryon) mass
      !> specific internal energy; in mid-step (sph_evolve.f90) it is predicted to the
      !! current time, and the closing kick sets it from uhalf, so at every synchronisation
      !! point it is the integrated u
      real(dp), allocatable :: u(:)
      !> rest-frame density; in SPH scenes it is not stored (particle_fields.f90
      !! sph_derived): it is density_sph / lorentz at every synchronisation point
      real(dp), allocatable :: rho(:)
      real(dp), allocatable :: h(:)             !< smoothing length
      real(dp), allocatable :: pot(:)           !< self-gravity potential per unit mass
      real(dp), allocatable :: lorentz(:)       !< Gamma = dt/dtau
      integer(i8), allocatable :: id(:)         !< stable particle ID
      integer, allocatable :: level(:)          !< block timestep level: dt = level_interval / 2**level
      !> the synchronisation interval the levels halve (0: not known, e.g. an old checkpoint);
      !! an interval of another length first converts the levels (sph_evolve.f90)
      real(dp) :: level_interval = 0.0_dp
      logical(flag_kind), allocatable :: remove(:)   !< flagged for removal at the next sync point
      !> the features of the scene that decide which SPH fields are stored
      !! (particles_allocate_sph; particle_fields.f90 need_*): steps split around the
      !! hole's flow, relativistic. Both .true. until a scene says otherwise (bindings)
      logical :: split_steps = .true.
      logical :: relativistic = .true.
      ! SPH scenes only (particles_allocate_sph)
      real(dp), allocatable :: vhalf(:, :)      !< (3, n) drift velocity of the step (see sph_evolve.f90)
      !> (3, n) with hole substeps: the velocity at the step end from the hole's flow, before
      !! the closing SPH half kick (not finite: the step is not split, sph_evolve.f90)
      real(dp), allocatable :: vflow(:, :)
      real(dp), allocatable :: vpred(:, :)      !< (3, n) velocity predicted to the current time
      real(dp), allocatable :: acc_sph(:, :)    !< (3, n) SPH pressure + viscous acceleration (-grad P / D)
      real(dp), allocatable :: acc_grav(:, :)   !< (3, n) self-gravity acceleration
      !> (3, n) scenes that are not relativistic: acc_sph + acc_grav, kept as one sum
      !! (neither is stored there; particle_fields.f90 need_newtonian)
      real(dp), allocatable :: acc_force(:, :)
      real(dp), allocatable :: uhalf(:)         !< u after the opening half kick
      real(dp), allocatable :: dudt(:)          !< du/dt (coordinate time)
      real(sp), allocatable :: omega(:)         !< grad-h factor
      real(sp), allocatable :: divv(:)          !< velocity divergence (= -dln D/dt)
      real(sp), allocatable :: curlv(:)         !< |curl v|
      real(sp), allocatable :: zeta(:)          !< softening-gradient term of self-gravity (Price & Monaghan 2007)
      real(sp), allocatable :: alpha(:)         !< artificial viscosity parameter
      real(sp), allocatable :: vsig(:)          !< signal velocity
      real(dp), allocatable :: density_sph(:)   !< SPH (coordinate) density D = sqrt(-g) Gamma rho
      real(dp), allocatable :: density_pred(:)  !< D predicted to the current time (inactive: from div v)
      real(dp), allocatable :: dpot_dt(:)       !< d Phi/dt along the particle (backward difference)
      real(dp), allocatable :: dlnlorentz_dt(:) !< d ln Gamma / dt (backward difference)
      logical(flag_kind), allocatable :: active(:)   !< ends its step at the current tick
      !> div v before the density solve of the current substep (for an active particle: at
      !! the start of the step it closes), for d(div v)/dt of the Cullen & Dehnen switch
      real(sp), allocatable :: divv_start(:)
   end type particles_t

   !> a reference to one field's array (particles_field): the pointer of its storage
   !! (particle_fields.f90 store_*) is associated, the others are null
   type, public :: field_ref_t
      real(dp), pointer :: real(:) => null()
      real(dp), pointer :: vec(:, :) => null()
      integer(i8), pointer :: i8(:) => null()
      integer, pointer :: int(:) => null()
      logical(flag_kind), pointer :: flag(:) => null()
      real(sp), pointer :: real_sp(:) => null()
   end type field_ref_t

   !> particles_field's n that releases the field
   integer, parameter :: release_field = -1

   public :: particles_allocate, particles_allocate_sph, particles_compact, particles_bytes_per_particle
   public :: particles_permute, particles_sort_by_id, particles_field, particles_has_family, particles_derive
   public :: field_ref_allocated

contains

   !> ref points at field f of parts (particle_fields.f90 index); with n present the
   !! field is first (re)allocated to n particles and set to its initial value (n =
   !! release_field: released, ref stays null). The one place that maps the table's rows
   !! to the components of particles_t.
   subroutine particles_field(parts, f, ref, n)
      type(particles_t), intent(inout), target :: parts
      integer, intent(in) :: f
      type(field_ref_t), intent(out) :: ref
      integer, intent(in), optional :: n
      select case (f)
      case (f_pos); call bind_vec(parts%pos, ref, f, n)
      case (f_vel); call bind_vec(parts%vel, ref, f, n)
      case (f_acc); call bind_vec(parts%acc, ref, f, n)
      case (f_mass); call bind_real(parts%mass, ref, f, n)
      case (f_u); call bind_real(parts%u, ref, f, n)
      case (f_rho); call bind_real(parts%rho, ref, f, n)
      case (f_h); call bind_real(parts%h, ref, f, n)
      case (f_pot); call bind_real(parts%pot, ref, f, n)
      case (f_lorentz); call bind_real(parts%lorentz, ref, f, n)
      case (f_id); call bind_i8(parts%id, ref, f, n)
      case (f_level); call bind_int(parts%level, ref, f, n)
      case (f_remove); call bind_flag(parts%remove, ref, f, n)
      case (f_vhalf); call bind_vec(parts%vhalf, ref, f, n)
      case (f_vpred); call bind_vec(parts%vpred, ref, f, n)
      case (f_acc_sph); call bind_vec(parts%acc_sph, ref, f, n)
      case (f_acc_grav); call bind_vec(parts%acc_grav, ref, f, n)
      case (f_acc_force); call bind_vec(parts%acc_force, ref, f, n)
      case (f_uhalf); call bind_real(parts%uhalf, ref, f, n)
      case (f_dudt); call bind_real(parts%dudt, ref, f, n)
      case (f_omega); call bind_real_sp(parts%omega, ref, f, n)
      case (f_divv); call bind_real_sp(parts%divv, ref, f, n)
      case (f_curlv); call bind_real_sp(parts%curlv, ref, f, n)
      case (f_zeta); call bind_real_sp(parts%zeta, ref, f, n)
      case (f_alpha); call bind_real_sp(parts%alpha, ref, f, n)
      case (f_vsig); call bind_real_sp(parts%vsig, ref, f, n)
      case (f_density_sph); call bind_real(parts%density_sph, ref, f, n)
      case (f_density_pred); call bind_real(parts%density_pred, ref, f, n)
      case (f_dpot_dt); call bind_real(parts%dpot_dt, ref, f, n)
      case (f_dlnlorentz_dt); call bind_real(parts%dlnlorentz_dt, ref, f, n)
      case (f_active); call bind_flag(parts%active, ref, f, n)
      case (f_divv_start); call bind_real_sp(parts%divv_start, ref, f, n)
      case (f_vflow); call bind_vec(parts%vflow, ref, f, n)
      end select
   end subroutine particles_field

   !> whether ref (particles_field) points at an allocated field
   pure logical function field_ref_allocated(ref) result(allocated_)
      type(field_ref_t), intent(in) :: ref
      allocated_ = associated(ref%real) .or. associated(ref%vec) .or. associated(ref%i8) .or. &
                   associated(ref%int) .or. associated(ref%flag) .or. associated(ref%real_sp)
   end function field_ref_allocated

   subroutine bind_vec(a, ref, f, n)
      real(dp), allocatable, target, intent(inout) :: a(:, :)
      type(field_ref_t), intent(inout) :: ref
      integer, intent(in) :: f
      integer, intent(in), optional :: n
      if (present(n)) then
         if (allocated(a)) deallocate (a)
         if (n == release_field) return
         allocate (a(3, n), source=particle_field_table(f)%initial)
      end if
      if (allocated(a)) ref%vec => a
   end subroutine bind_vec

   subroutine bind_real(a, ref, f, n)
      real(dp), allocatable, target, intent(inout) :: a(:)
      type(field_ref_t), intent(inout) :: ref
      integer, intent(in) :: f
      integer, intent(in), optional :: n
      if (present(n)) then
         if (allocated(a)) deallocate (a)
         if (n == release_field) return
         allocate (a(n), source=particle_field_table(f)%initial)
      end if
      if (allocated(a)) ref%real => a
   end subroutine bind_real

   subroutine bind_real_sp(a, ref, f, n)
      real(sp), allocatable, target, intent(inout) :: a(:)
      type(field_ref_t), intent(inout) :: ref
      integer, intent(in) :: f
      integer, intent(in), optional :: n
      if (present(n)) then
         if (allocated(a)) deallocate (a)
         if (n == release_field) return
         allocate (a(n), source=real(particle_field_table(f)%initial, sp))
      end if
      if (allocated(a)) ref%real_sp => a
   end subroutine bind_real_sp

   subroutine bind_i8(a, ref, f, n)
      integer(i8), allocatable, target, intent(inout) :: a(:)
      type(field_ref_t), intent(inout) :: ref
      integer, intent(in) :: f
      integer, intent(in), optional :: n
      if (present(n)) then
         if (allocated(a)) deallocate (a)
         if (n == release_field) return
         allocate (a(n), source=int(particle_field_table(f)%initial, i8))
      end if
      if (allocated(a)) ref%i8 => a
   end subroutine bind_i8

   subroutine bind_int(a, ref, f, n)
      integer, allocatable, target, intent(inout) :: a(:)
      type(field_ref_t), intent(inout) :: ref
      integer, intent(in) :: f
      integer, intent(in), optional :: n
      if (present(n)) then
         if (allocated(a)) deallocate (a)
         if (n == release_field) return
         allocate (a(n), source=int(particle_field_table(f)%initial))
      end if
      if (allocated(a)) ref%int => a
   end subroutine bind_int

   subroutine bind_flag(a, ref, f, n)
      logical(flag_kind), allocatable, target, intent(inout) :: a(:)
      type(field_ref_t), intent(inout) :: ref
      integer, intent(in) :: f
      integer, intent(in), optional :: n
      if (present(n)) then
         if (allocated(a)) deallocate (a)
         if (n == release_field) return
         allocate (a(n), source=logical(particle_field_table(f)%initial /= 0.0_dp, flag_kind))
      end if
      if (allocated(a)) ref%flag => a
   end subroutine bind_flag

   !> the fields of every scene, for n particles (the SPH fields are left as they are)
   subroutine particles_allocate(parts, n)
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: n
      parts%n = n
      call allocate_family(parts, family_base, n)
   end subroutine particles_allocate

   !> the SPH fields, next to those of particles_allocate, for the scene's features
   !! (split_steps, relativistic: particles_t; absent, those already recorded in parts):
   !! the fields the features do not need (particle_fields.f90 need_*) and the fields the
   !! SPH fields derive (sph_derived) are released
   subroutine particles_allocate_sph(parts, split_steps, relativistic)
      type(particles_t), intent(inout) :: parts
      logical, intent(in), optional :: split_steps, relativistic
      type(field_ref_t) :: ref
      integer :: f
      if (present(split_steps)) parts%split_steps = split_steps
      if (present(relativistic)) parts%relativistic = relativistic
      do f = 1, n_particle_fields
         if (particle_field_table(f)%family /= family_sph) cycle
         if (particle_field_needed(f, parts%split_steps, parts%relativistic)) then
            call particles_field(parts, f, ref, parts%n)
         else
            call particles_field(parts, f, ref, release_field)
         end if
      end do
      if (allocated(parts%rho)) deallocate (parts%rho)
   end subroutine particles_allocate_sph

   !> field f (a real field marked sph_derived) of particles 1:size(values), from the SPH fields:
   !! rho = density_sph / lorentz (at every step end and synchronisation point, the
   !! rest-frame density that eq. 3.10 defines, rho = D / Gamma)
   subroutine particles_derive(parts, f, values)
      type(particles_t), intent(in) :: parts
      integer, intent(in) :: f
      real(dp), intent(out) :: values(:)
      integer :: n
      n = size(values)
      select case (f)
      case (f_rho); values(1:n) = parts%density_sph(1:n)/parts%lorentz(1:n)
      case default; error stop 'particles_derive: not a derived field'
      end select
   end subroutine particles_derive

   subroutine allocate_family(parts, family, n)
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: family, n
      type(field_ref_t) :: ref
      integer :: f
      do f = 1, n_particle_fields
         if (particle_field_table(f)%family == family) call particles_field(parts, f, ref, n)
      end do
   end subroutine allocate_family

   !> whether the fields of a family (particle_fields.f90 family_*) are allocated
   function particles_has_family(parts, family) result(has)
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: family
      logical :: has
      type(field_ref_t) :: ref
      integer :: f
      has = .false.
      f = findloc(particle_field_table%family, family, dim=1)
      if (f == 0) return
      call particles_field(parts, f, ref)
      has = field_ref_allocated(ref)
   end function particles_has_family

   !> bytes of particle storage per particle (for the memory report)
   function particles_bytes_per_particle(parts) result(bytes)
      type(particles_t), intent(inout) :: parts
      integer :: bytes
      integer :: f
      type(field_ref_t) :: ref
      bytes = 0
      do f = 1, n_particle_fields
         call particles_field(parts, f, ref)
         if (field_ref_allocated(ref)) bytes = bytes + field_bytes(f)
      end do
   end function particles_bytes_per_particle

   !> reorder every particle array: slot k takes the particle that was at order(k)
   subroutine particles_permute(parts, order)
      type(particles_t), intent(inout) :: parts
      integer, intent(in) :: order(:)
      type(field_ref_t) :: ref
      integer :: n, f
      n = parts%n
      do f = 1, n_particle_fields
         call particles_field(parts, f, ref)
         if (associated(ref%vec)) call permute(ref%vec(:, 1:n), order)
         if (associated(ref%real)) call permute(ref%real(1:n), order)
         if (associated(ref%i8)) call permute(ref%i8(1:n), order)
         if (associated(ref%int)) call permute(ref%int(1:n), order)
         if (associated(ref%flag)) call permute(ref%flag(1:n), order)
         if (associated(ref%real_sp)) call permute(ref%real_sp(1:n), order)
      end do
   end subroutine particles_permute

   !> sort the particles by ParticleID (before files are written)
   subroutine particles_sort_by_id(parts)
      type(particles_t), intent(inout) :: parts
      integer, allocatable :: order(:)
      integer :: k
      if (parts%n < 2) return
      if (all([(parts%id(k) < parts%id(k + 1), k=1, parts%n - 1)])) return
      allocate (order(parts%n))
      call sort_index(parts%id(1:parts%n), order)
      call particles_permute(parts, order)
   end subroutine particles_sort_by_id

   !> remove the flagged particles, keeping the order of the others; returns how many went
   subroutine particles_compact(parts, n_removed)
      type(particles_t), intent(inout) :: parts
      integer, intent(out) :: n_removed
      type(field_ref_t) :: ref
      integer, allocatable :: keep(:)
      integer :: k, kept, f
      keep = pack([(k, k=1, parts%n)], .not. parts%remove(1:parts%n))
      kept = size(keep)
      n_removed = parts%n - kept
      if (n_removed > 0) then
         do f = 1, n_particle_fields
            call particles_field(parts, f, ref)
            if (associated(ref%vec)) ref%vec(:, 1:kept) = ref%vec(:, keep)
            if (associated(ref%real)) ref%real(1:kept) = ref%real(keep)
            if (associated(ref%i8)) ref%i8(1:kept) = ref%i8(keep)
            if (associated(ref%int)) ref%int(1:kept) = ref%int(keep)
            if (associated(ref%flag)) ref%flag(1:kept) = ref%flag(keep)
            if (associated(ref%real_sp)) ref%real_sp(1:kept) = ref%real_sp(keep)
         end do
      end if
      parts%n = kept
      parts%remove(1:kept) = .false._flag_kind
   end subroutine particles_compact

end module particles
