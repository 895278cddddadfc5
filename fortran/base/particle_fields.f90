!> particle_fields: the one table of the particle fields. For each field of particles_t
!! (particles.f90) it gives the name, the dataset name in files, units, description,
!! storage (type and rank), the family that allocates it, the value it starts with, and
!! where it is written: snapshots (PartType0, every scene or only with gas) or
!! checkpoints (group Checkpoint). Allocation, permutation, compaction, the snapshot and
!! checkpoint writers and readers, and the Python reader (through bind_sph
!! particle_field_table) all loop over this table.
!!
!! Adding a field: a component in particles_t, a row here, a case in particles_field.
!! A field that follows from the SPH fields (sph_derived) is not stored in SPH scenes: a
!! case in particles_derive forms it for the writers.
module particle_fields
   use kinds, only: dp, sp, i8, flag_kind
   implicit none
   private

   !> storage of a field: real (n), real (3,n), integer(i8) (n), integer (n), logical (n),
   !! real(sp) (n) (kinds.f90: an auxiliary computed in double precision and stored in
   !! single, docs/decisions/memory.md)
   integer, parameter, public :: store_real = 1, store_vec = 2, store_i8 = 3, store_int = 4, store_flag = 5, &
                                 store_real_sp = 6
   !> which allocation makes the field: every scene, or SPH scenes (particles_allocate_sph)
   integer, parameter, public :: family_base = 1, family_sph = 2
   !> where the field is written: nowhere, snapshots (every scene), snapshots with gas
   !! fields only (not for test particles), checkpoints
   integer, parameter, public :: out_none = 0, out_snapshot = 1, out_snapshot_gas = 2, out_checkpoint = 3
   !> a snapshot field absent from a file being read: the run fails; the field keeps its
   !! initial value; it becomes 1; it becomes 1..n (IDs)
   integer, parameter, public :: absent_fails = 1, absent_initial = 2, absent_one = 3, absent_index = 4
   !> which SPH scenes need a field: all; those that split steps around the hole's flow
   !! (hole substeps); relativistic ones (the force covector's dP/dt and dPhi/dt terms
   !! and the pressure's Gamma); the others (SPH and self-gravity kept as one sum)
   integer, parameter, public :: need_always = 0, need_split = 1, need_relativistic = 2, need_newtonian = 3

   type, public :: field_t
      character(len=16) :: name = ''          !< particles_t component
      character(len=24) :: dataset = ''       !< dataset name in files ('' if never written)
      character(len=48) :: units = ''
      character(len=96) :: description = ''
      integer :: storage = store_real
      integer :: family = family_base
      integer :: output = out_none
      real(dp) :: initial = 0.0_dp            !< value at allocation (flags: /= 0 is .true.)
      integer :: absent = absent_initial      !< snapshot read of a file without the field
      !> where the SPH family is allocated, the field is not stored but follows from the
      !! SPH fields (particles.f90 particles_derive): particles_allocate_sph releases it,
      !! and the writers form it when they write it
      logical :: sph_derived = .false.
      !> an SPH field that only some scenes need (need_*): particles_allocate_sph allocates
      !! it where the scene's features ask for it and releases it elsewhere
      integer :: need = need_always
   end type field_t

   character(len=*), parameter :: len_unit = 'code length (UnitLength_in_cm)'
   character(len=*), parameter :: vel_unit = 'code velocity (UnitVelocity_in_cm_per_s)'
   character(len=*), parameter :: acc_unit = 'code velocity / code time'
   character(len=*), parameter :: u_unit = 'code velocity^2'
   character(len=*), parameter :: rate_unit = '1 / code time'
   character(len=*), parameter :: dens_unit = 'code mass / code length^3'

   !> field indices into particle_field_table, in its order
   integer, parameter, public :: f_pos = 1, f_vel = 2, f_id = 3, f_mass = 4, f_lorentz = 5, f_u = 6, &
                                 f_rho = 7, f_h = 8, f_pot = 9, f_acc = 10, f_level = 11, f_remove = 12, &
                                 f_zeta = 13, f_dudt = 14, f_omega = 15, f_divv = 16, f_curlv = 17, &
                                 f_alpha = 18, f_vsig = 19, f_density_sph = 20, &
                                 f_dpot_dt = 21, f_dlnlorentz_dt = 22, f_acc_sph = 23, f_acc_grav = 24, &
                                 f_acc_force = 25, f_vhalf = 26, f_vpred = 27, f_uhalf = 28, f_density_pred = 29, &
                                 f_active = 30, f_divv_start = 31, f_vflow = 32
   integer, parameter, public :: n_particle_fields = 32

   type(field_t), parameter, public :: particle_field_table(n_particle_fields) = [ &
      field_t('pos', 'Coordinates', len_unit, &
              'Cartesian-like position in the coordinates named by Header/Coords', &
              store_vec, family_base, out_snapshot, 0.0_dp, absent_fails), &
      field_t('vel', 'Velocities', vel_unit, 'coordinate velocity dx/dt', &
              store_vec, family_base, out_snapshot, 0.0_dp, absent_initial), &
      field_t('id', 'ParticleIDs', '', 'stable particle identifier', &
              store_i8, family_base, out_snapshot, 0.0_dp, absent_index), &
      field_t('mass', 'Masses', 'code mass (UnitMass_in_g)', 'rest (baryon) mass', &
              store_real, family_base, out_snapshot, 0.0_dp, absent_one), &
      field_t('lorentz', 'LorentzFactor', '', 'Gamma = dt/dtau, eq. (3.8)', &
              store_real, family_base, out_snapshot, 1.0_dp, absent_initial), &
      field_t('u', 'InternalEnergy', u_unit, 'specific internal energy u (rest frame)', &
              store_real, family_base, out_snapshot_gas, 0.0_dp, absent_initial), &
      field_t('rho', 'Density', dens_unit, 'rest-frame density (conserved SPH density / Gamma)', &
              store_real, family_base, out_snapshot_gas, 0.0_dp, absent_initial, sph_derived=.true.), &
      field_t('h', 'SmoothingLength', len_unit, 'SPH smoothing length h (kernel support 2h)', &
              store_real, family_base, out_snapshot_gas, 0.0_dp, absent_initial), &
      field_t('pot', 'Potential', u_unit, 'self-gravity potential per unit mass (no black hole)', &
              store_real, family_base, out_snapshot_gas, 0.0_dp, absent_initial), &
      field_t('acc', 'Accelerations', 'code', 'd2x/dt2 at the state', &
              store_vec, family_base, out_checkpoint), &
      field_t('level', 'Levels', '', 'block timestep level', &
              store_int, family_base, out_checkpoint), &
      field_t('remove', '', '', 'flagged for removal (accretion) at the next synchronisation point', &
              store_flag, family_base, out_none), &
      field_t('zeta', 'SPH_Zeta', u_unit, &
              'softening-gradient term of self-gravity (Price & Monaghan 2007)', &
              store_real_sp, family_sph, out_checkpoint), &
      field_t('dudt', 'SPH_Dudt', 'code velocity^2 / code time', 'du/dt (coordinate time)', &
              store_real, family_sph, out_checkpoint), &
      field_t('omega', 'SPH_Omega', '', 'grad-h factor', &
              store_real_sp, family_sph, out_checkpoint, 1.0_dp), &
      field_t('divv', 'SPH_Divv', rate_unit, 'velocity divergence (= -dln D/dt)', &
              store_real_sp, family_sph, out_checkpoint), &
      field_t('curlv', 'SPH_Curlv', rate_unit, '|curl v|', &
              store_real_sp, family_sph, out_checkpoint), &
      field_t('alpha', 'SPH_Alpha', '', 'artificial viscosity parameter', &
              store_real_sp, family_sph, out_checkpoint), &
      field_t('vsig', 'SPH_Vsig', 'code velocity', 'signal velocity', &
              store_real_sp, family_sph, out_checkpoint), &
      field_t('density_sph', 'SPH_DensitySPH', dens_unit, 'SPH (coordinate) density D = sqrt(-g) Gamma rho', &
              store_real, family_sph, out_checkpoint), &
      field_t('dpot_dt', 'SPH_DpotDt', 'code velocity^2 / code time', &
              'd Phi/dt along the particle (backward difference)', &
              store_real, family_sph, out_checkpoint, need=need_relativistic), &
      field_t('dlnlorentz_dt', 'SPH_DlnLorentzDt', rate_unit, 'd ln Gamma / dt (backward difference)', &
              store_real, family_sph, out_checkpoint, need=need_relativistic), &
      field_t('acc_sph', 'SPH_AccSPH', acc_unit, 'SPH pressure + viscous acceleration (-grad P / D)', &
              store_vec, family_sph, out_checkpoint, need=need_relativistic), &
      field_t('acc_grav', 'SPH_AccGrav', acc_unit, 'self-gravity acceleration', &
              store_vec, family_sph, out_checkpoint, need=need_relativistic), &
      field_t('acc_force', 'SPH_AccForce', acc_unit, &
              'SPH pressure + viscous + self-gravity acceleration (scenes that are not relativistic)', &
              store_vec, family_sph, out_checkpoint, need=need_newtonian), &
      field_t('vhalf', '', vel_unit, 'drift velocity of the step (after the opening kick; hole substeps: chord)', &
              store_vec, family_sph, out_none), &
      field_t('vpred', '', vel_unit, 'velocity predicted to the current time', &
              store_vec, family_sph, out_none), &
      field_t('uhalf', '', u_unit, 'u after the opening half kick', &
              store_real, family_sph, out_none), &
      field_t('density_pred', '', dens_unit, 'D predicted to the current time (inactive: from div v)', &
              store_real, family_sph, out_none), &
      field_t('active', '', '', 'ends its step at the current tick', &
              store_flag, family_sph, out_none), &
      field_t('divv_start', '', rate_unit, 'div v before the density solve of the current substep', &
              store_real_sp, family_sph, out_none), &
      field_t('vflow', '', vel_unit, 'velocity at the step end after the hole substeps, before the closing kick', &
              store_vec, family_sph, out_none, need=need_split)]

   public :: field_bytes, table_bytes, particle_field_needed

contains

   !> bytes per particle of field f
   pure function field_bytes(f) result(bytes)
      integer, intent(in) :: f
      integer :: bytes
      select case (particle_field_table(f)%storage)
      case (store_vec)
         bytes = 3*storage_size(1.0_dp)/8
      case (store_real)
         bytes = storage_size(1.0_dp)/8
      case (store_real_sp)
         bytes = storage_size(1.0_sp)/8
      case (store_i8)
         bytes = storage_size(0_i8)/8
      case (store_int)
         bytes = storage_size(1)/8
      case default
         bytes = storage_size(.true._flag_kind)/8
      end select
   end function field_bytes

   !> bytes per particle of every field of the table that is stored (with sph: the SPH
   !! family too, and not the fields it derives; split, relativistic: the features of the
   !! scene, particle_fields_needed)
   pure function table_bytes(sph, split, relativistic) result(bytes)
      logical, intent(in) :: sph, split, relativistic
      integer :: bytes, f
      bytes = 0
      do f = 1, n_particle_fields
         ! a field the SPH fields derive is not stored where they are (rho)
         if (sph .and. particle_field_table(f)%sph_derived) cycle
         if (particle_field_table(f)%family == family_base) then
            bytes = bytes + field_bytes(f)
         else if (sph) then
            if (particle_field_needed(f, split, relativistic)) bytes = bytes + field_bytes(f)
         end if
      end do
   end function table_bytes

   !> whether a scene with these features needs SPH field f (particle_field_table need)
   pure logical function particle_field_needed(f, split, relativistic) result(needed)
      integer, intent(in) :: f
      logical, intent(in) :: split, relativistic
      select case (particle_field_table(f)%need)
      case (need_split)
         needed = split
      case (need_relativistic)
         needed = relativistic
      case (need_newtonian)
         needed = .not. relativistic
      case default
         needed = .true.
      end select
   end function particle_field_needed

end module particle_fields
