!> snapshot: the snapshot file layout of CONTRACT.md (GADGET/SWIFT-like HDF5) and the
!! accreted-particle record. The particle fields, their dataset names, units and
!! descriptions come from the one table, particle_fields.f90 (fields_write and
!! fields_read loop over it; checkpoint.f90 uses them too); readers list the datasets
!! from the file. Every file is written to
!! a temporary name and renamed, so a crash never leaves a half-written snapshot.
module snapshot
   use kinds, only: dp, i8
   use units, only: unit_system_t
   use particles, only: particles_t, particles_allocate, particles_field, field_ref_t, particles_has_family, &
                        field_ref_allocated, &
                        particles_derive
   use particle_fields
   use io_hdf5
   use file_utils, only: rename_file, remove_file
   use sorting, only: sort_index
   use, intrinsic :: ieee_arithmetic, only: ieee_is_finite
   use version, only: code_version, code_source
   implicit none
   private

   !> what describes a snapshot beyond its particles
   type, public :: snapshot_header_t
      real(dp) :: time = 0.0_dp                 !< code units since the start
      real(dp) :: time_since_pericentre = 0.0_dp
      logical :: has_pericentre = .false.
      character(len=16) :: scene = ''
      character(len=16) :: coords = ''
      real(dp) :: spin = 0.0_dp
      real(dp) :: bh_mass_msun = 0.0_dp
      type(unit_system_t) :: units
      logical :: gas = .true.                   !< write the gas fields (not for test particles)
      real(dp) :: gamma = 5.0_dp/3.0_dp
      logical :: has_orbit = .false.            !< scene tde: the initial centre-of-mass state
      real(dp) :: orbit_pos(3) = 0.0_dp, orbit_vel(3) = 0.0_dp, pericentre_time = 0.0_dp
      real(dp) :: star_mass_msun = 0.0_dp, star_radius_rsun = 0.0_dp, beta = 0.0_dp
   end type snapshot_header_t

   public :: snapshot_write, snapshot_read, snapshot_read_units, accreted_write, snapshot_name
   public :: particles_check, snapshot_has
   public :: fields_write, fields_read

contains

   pure function snapshot_name(dir, index) result(path)
      character(len=*), intent(in) :: dir
      integer, intent(in) :: index
      character(len=:), allocatable :: path
      character(len=16) :: buf
      write (buf, '("snap_",i4.4,".h5")') index
      path = trim(dir)//'/'//trim(buf)
   end function snapshot_name

   !> parts is not changed (inout, target: the field table's accessor points into it)
   subroutine snapshot_write(path, header, parts, ierr)
      character(len=*), intent(in) :: path
      type(snapshot_header_t), intent(in) :: header
      type(particles_t), intent(inout), target :: parts
      integer, intent(out) :: ierr
      integer(hid_t) :: file_id, group
      integer :: n, status
      integer :: counts(6)
      character(len=:), allocatable :: tmp

      n = parts%n
      tmp = trim(path)//'.tmp'
      call h5_create(tmp, file_id, ierr)
      if (ierr /= 0) return
      counts = 0
      counts(1) = n

      call h5_group_create(file_id, 'Header', group, ierr)
      if (ierr /= 0) goto 90
      call h5_attr_write(group, 'Time', header%time, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'NumPart_ThisFile', counts, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'NumPart_Total', counts, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'NumPart_Total_HighWord', [0, 0, 0, 0, 0, 0], status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'MassTable', [0.0_dp, 0.0_dp, 0.0_dp, 0.0_dp, 0.0_dp, 0.0_dp], status)
      ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'NumFilesPerSnapshot', 1, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'BoxSize', 0.0_dp, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'Redshift', 0.0_dp, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'Flag_DoublePrecision', 1, status); ierr = max(ierr, abs(status))
      call h5_attr_write_string(group, 'Scene', header%scene, status); ierr = max(ierr, abs(status))
      call h5_attr_write_string(group, 'CodeVersion', 'tdek '//code_version//' ('//code_source//')', status)
      ierr = max(ierr, abs(status))
      call h5_attr_write_string(group, 'Coords', header%coords, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'Spin', header%spin, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'BlackHoleMass_Msun', header%bh_mass_msun, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'UnitLength_in_cm', header%units%length_cm, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'UnitMass_in_g', header%units%mass_g, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'UnitTime_in_s', header%units%time_s, status); ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'UnitVelocity_in_cm_per_s', header%units%velocity_cm_s, status)
      ierr = max(ierr, abs(status))
      call h5_attr_write(group, 'Gamma', header%gamma, status); ierr = max(ierr, abs(status))
      if (header%has_orbit) then
         call h5_attr_write(group, 'InitialCMPosition', header%orbit_pos, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'InitialCMVelocity', header%orbit_vel, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'PericentreTime', header%pericentre_time, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'StarMass_Msun', header%star_mass_msun, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'StarRadius_Rsun', header%star_radius_rsun, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'Beta', header%beta, status); ierr = max(ierr, abs(status))
      end if
      if (header%has_pericentre) then
         call h5_attr_write(group, 'TimeSincePericentre', header%time_since_pericentre, status)
         ierr = max(ierr, abs(status))
      end if
      call h5_group_close(group, status)
      if (ierr /= 0) goto 90

      call h5_group_create(file_id, 'PartType0', group, ierr)
      if (ierr /= 0) goto 90
      call fields_write(group, parts, out_snapshot, family_base, n, ierr)
      if (header%gas) call fields_write(group, parts, out_snapshot_gas, family_base, n, ierr)
      call h5_group_close(group, status)
90    continue
      call h5_close(file_id, status)
      if (ierr == 0) ierr = abs(status)
      if (ierr == 0) call rename_file(tmp, path, ierr)
      ! a failed write (a full disk, a file-size limit) leaves nothing behind
      if (ierr /= 0) call remove_file(tmp, status)
   end subroutine snapshot_write

   !> read particles from a snapshot-layout file; Velocities, ParticleIDs, Masses and gas
   !! fields are optional (zero velocity, IDs 1..n, unit mass, zero gas fields)
   subroutine snapshot_read(path, parts, time, ierr, msg)
      character(len=*), intent(in) :: path
      type(particles_t), intent(inout), target :: parts
      real(dp), intent(out) :: time
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer(hid_t) :: file_id, group, header
      integer :: n, status
      character(len=160) :: bad

      msg = ''
      bad = ''
      time = 0.0_dp
      call h5_open_read(path, file_id, ierr)
      if (ierr /= 0) then
         msg = trim(path)//': not a readable HDF5 file'
         return
      end if
      call h5_group_open(file_id, 'PartType0', group, ierr)
      if (ierr /= 0) then
         msg = trim(path)//': has no group PartType0'
         call h5_close(file_id, status)
         return
      end if
      call h5_dset_rows(group, 'Coordinates', n, ierr)
      if (ierr /= 0) then
         msg = trim(path)//': PartType0/Coordinates missing'
         goto 90
      end if
      call particles_allocate(parts, n)
      if (n == 0) goto 80   ! a run whose particles were all accreted
      call fields_read(group, parts, out_snapshot, family_base, .false., ierr, bad)
      if (ierr == 0) call fields_read(group, parts, out_snapshot_gas, family_base, .false., ierr, bad)
80    continue
      if (h5_link_exists(file_id, 'Header')) then
         call h5_group_open(file_id, 'Header', header, status)
         if (status == 0) then
            call h5_attr_read(header, 'Time', time, status)
            call h5_group_close(header, status)
         end if
      end if
      if (ierr /= 0) then
         msg = 'PartType0/Coordinates could not be read'
         if (len_trim(bad) > 0) msg = 'PartType0/'//trim(bad)
      end if
90    continue
      call h5_group_close(group, status)
      call h5_close(file_id, status)
   end subroutine snapshot_read

   !> the Unit* header attributes of a snapshot; found = .false. when absent
   subroutine snapshot_read_units(path, units, found, scene)
      character(len=*), intent(in) :: path
      type(unit_system_t), intent(out) :: units
      logical, intent(out) :: found
      character(len=*), intent(out), optional :: scene   !< the Header's Scene ('' if absent)
      integer(hid_t) :: file_id, header
      integer :: ierr, s1, s2, s3, s4, s5
      found = .false.
      if (present(scene)) scene = ""
      call h5_open_read(path, file_id, ierr)
      if (ierr /= 0) return
      if (h5_link_exists(file_id, 'Header')) then
         call h5_group_open(file_id, 'Header', header, ierr)
         if (ierr == 0) then
            call h5_attr_read(header, 'UnitLength_in_cm', units%length_cm, s1)
            call h5_attr_read(header, 'UnitMass_in_g', units%mass_g, s2)
            call h5_attr_read(header, 'UnitTime_in_s', units%time_s, s3)
            call h5_attr_read(header, 'UnitVelocity_in_cm_per_s', units%velocity_cm_s, s4)
            found = s1 == 0 .and. s2 == 0 .and. s3 == 0 .and. s4 == 0 .and. units%length_cm > 0.0_dp &
                    .and. units%mass_g > 0.0_dp .and. units%time_s > 0.0_dp
            if (present(scene)) then
               call h5_attr_read_string(header, 'Scene', scene, s5)
               if (s5 /= 0) scene = ""
            end if
            call h5_group_close(header, ierr)
         end if
      end if
      call h5_close(file_id, ierr)
   end subroutine snapshot_read_units

   !> accreted.h5: ParticleIDs, Masses, Time of every particle removed at the horizon
   subroutine accreted_write(path, ids, masses, times, n, ierr)
      character(len=*), intent(in) :: path
      integer, intent(in) :: n
      integer(i8), intent(in) :: ids(:)
      real(dp), intent(in) :: masses(:), times(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: file_id
      integer :: status
      character(len=:), allocatable :: tmp
      tmp = trim(path)//'.tmp'
      call h5_create(tmp, file_id, ierr)
      if (ierr /= 0) return
      call h5_dset_write(file_id, 'ParticleIDs', ids(1:n), '', 'IDs of accreted particles', status)
      ierr = max(ierr, abs(status))
      call h5_dset_write(file_id, 'Masses', masses(1:n), 'code mass', 'rest mass at removal', status)
      ierr = max(ierr, abs(status))
      call h5_dset_write(file_id, 'Time', times(1:n), 'code time since start', &
                         'synchronisation time at which the particle was removed', status)
      ierr = max(ierr, abs(status))
      call h5_close(file_id, status)
      if (ierr == 0) ierr = abs(status)
      if (ierr == 0) call rename_file(tmp, path, ierr)
      if (ierr /= 0) call remove_file(tmp, status)
   end subroutine accreted_write

   !> write to loc the fields of one table output (particle_fields.f90 out_*) and family,
   !! rows 1:n, with their Units and Description; fields not allocated are skipped
   subroutine fields_write(loc, parts, output, family, n, ierr)
      integer(hid_t), intent(in) :: loc
      type(particles_t), intent(inout), target :: parts
      integer, intent(in) :: output, family, n
      integer, intent(inout) :: ierr
      type(field_ref_t) :: ref
      type(field_t) :: d
      integer :: f, status
      real(dp), allocatable :: derived(:)
      do f = 1, n_particle_fields
         d = particle_field_table(f)
         if (d%output /= output .or. d%family /= family) cycle
         call particles_field(parts, f, ref)
         status = 0
         if (d%sph_derived .and. particles_has_family(parts, family_sph)) then
            ! not stored in SPH scenes: formed here, one field at a time
            allocate (derived(n))
            call particles_derive(parts, f, derived)
            call h5_dset_write(loc, trim(d%dataset), derived, d%units, d%description, status)
            deallocate (derived)
         else if (associated(ref%vec)) then
            call h5_dset_write(loc, trim(d%dataset), ref%vec(:, 1:n), d%units, d%description, status)
         else if (associated(ref%real)) then
            call h5_dset_write(loc, trim(d%dataset), ref%real(1:n), d%units, d%description, status)
         else if (associated(ref%real_sp)) then
            call h5_dset_write(loc, trim(d%dataset), ref%real_sp(1:n), d%units, d%description, status)
         else if (associated(ref%i8)) then
            call h5_dset_write(loc, trim(d%dataset), ref%i8(1:n), d%units, d%description, status)
         else if (associated(ref%int)) then
            call h5_dset_write(loc, trim(d%dataset), ref%int(1:n), d%units, d%description, status)
         end if
         ierr = max(ierr, abs(status))
      end do
   end subroutine fields_write

   !> read from loc the fields of one table output and family into the allocated arrays
   !! of parts (rows: their size). required: a missing or unreadable field sets ierr.
   !! Otherwise only fields marked absent_fails do, and a missing field takes its table
   !! rule (absent_initial: kept, absent_one: 1, absent_index: 1..n)
   subroutine fields_read(loc, parts, output, family, required, ierr, bad, skip)
      integer(hid_t), intent(in) :: loc
      type(particles_t), intent(inout), target :: parts
      integer, intent(in) :: output, family
      logical, intent(in) :: required
      integer, intent(inout) :: ierr
      !> the first dataset that is there but not of the table's shape and type, or that
      !! cannot be read, with what is wrong ('' if none)
      character(len=*), intent(out), optional :: bad
      !> fields (particle_fields.f90 f_*) the caller reads itself
      integer, intent(in), optional :: skip(:)
      type(field_ref_t) :: ref
      type(field_t) :: d
      integer :: f, status, k, rank
      integer(hsize_t) :: dims(2)
      logical :: is_integer, fits
      character(len=160) :: problem
      problem = ''
      do f = 1, n_particle_fields
         d = particle_field_table(f)
         if (d%output /= output .or. d%family /= family) cycle
         if (present(skip)) then
            if (any(skip == f)) cycle
         end if
         call particles_field(parts, f, ref)
         ! a field the scene does not store (particle_fields.f90 need_*) is not read
         if (.not. field_ref_allocated(ref)) cycle
         status = 1
         if (h5_link_exists(loc, trim(d%dataset))) then
            call h5_dset_shape(loc, trim(d%dataset), rank, dims, is_integer, status)
            if (associated(ref%vec)) then
               fits = rank == 2 .and. dims(1) == 3 .and. dims(2) == size(ref%vec, 2)
            else if (associated(ref%real)) then
               fits = rank == 1 .and. dims(1) == size(ref%real)
            else if (associated(ref%real_sp)) then
               fits = rank == 1 .and. dims(1) == size(ref%real_sp) .and. .not. is_integer
            else if (associated(ref%i8)) then
               fits = rank == 1 .and. dims(1) == size(ref%i8) .and. is_integer
            else if (associated(ref%int)) then
               fits = rank == 1 .and. dims(1) == size(ref%int) .and. is_integer
            else
               fits = .true.
            end if
            if (status /= 0 .or. .not. fits) then
               if (len_trim(problem) == 0) problem = trim(d%dataset)//': '//expected_shape(ref)
               ierr = max(ierr, 2)
               cycle
            end if
            if (associated(ref%vec)) call h5_dset_read(loc, trim(d%dataset), ref%vec, status)
            if (associated(ref%real)) call h5_dset_read(loc, trim(d%dataset), ref%real, status)
            if (associated(ref%real_sp)) call h5_dset_read(loc, trim(d%dataset), ref%real_sp, status)
            if (associated(ref%i8)) call h5_dset_read(loc, trim(d%dataset), ref%i8, status)
            if (associated(ref%int)) call h5_dset_read(loc, trim(d%dataset), ref%int, status)
            if (status /= 0) then
               if (len_trim(problem) == 0) problem = trim(d%dataset)//': cannot be read'
               ierr = max(ierr, abs(status))
            end if
         else if (d%absent == absent_one .and. associated(ref%real)) then
            ref%real = 1.0_dp
         else if (d%absent == absent_index .and. associated(ref%i8)) then
            ref%i8 = [(int(k, i8), k=1, size(ref%i8))]
         end if
         if (required .or. d%absent == absent_fails) ierr = max(ierr, abs(status))
      end do
      if (present(bad)) bad = problem
   end subroutine fields_read

   !> what a field's dataset must be, for messages
   function expected_shape(ref) result(text)
      type(field_ref_t), intent(in) :: ref
      character(len=:), allocatable :: text
      character(len=24) :: n
      if (associated(ref%vec)) then
         write (n, '(i0)') size(ref%vec, 2)
         text = 'must be a real array of shape ('//trim(n)//', 3), one row per particle of Coordinates'
      else if (associated(ref%real)) then
         write (n, '(i0)') size(ref%real)
         text = 'must be a real array of '//trim(n)//' values, one per particle of Coordinates'
      else if (associated(ref%real_sp)) then
         write (n, '(i0)') size(ref%real_sp)
         text = 'must be a real array of '//trim(n)//' values, one per particle of Coordinates'
      else
         text = 'must be an integer array with one value per particle of Coordinates'
      end if
   end function expected_shape

   !> whether the snapshot at path has dataset PartType0/name
   logical function snapshot_has(path, name)
      character(len=*), intent(in) :: path, name
      integer(hid_t) :: file_id, group
      integer :: status
      snapshot_has = .false.
      call h5_open_read(path, file_id, status)
      if (status /= 0) return
      call h5_group_open(file_id, 'PartType0', group, status)
      if (status == 0) then
         snapshot_has = h5_link_exists(group, name)
         call h5_group_close(group, status)
      end if
      call h5_close(file_id, status)
   end function snapshot_has

   !> the values of particles read from a file: finite positions and velocities, unique
   !! ParticleIDs, positive finite masses, and with gas a finite InternalEnergy >= 0 and a
   !! finite SmoothingLength >= 0. ierr = 2, msg naming the dataset and the first particle
   subroutine particles_check(parts, gas, ierr, msg)
      type(particles_t), intent(in) :: parts
      logical, intent(in) :: gas
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer :: k, n
      integer, allocatable :: order(:)
      ierr = 0
      msg = ''
      n = parts%n
      do k = 1, n
         if (.not. all(ieee_is_finite(parts%pos(:, k)))) then
            call fault('PartType0/Coordinates', k, 'is not finite')
         else if (.not. all(ieee_is_finite(parts%vel(:, k)))) then
            call fault('PartType0/Velocities', k, 'is not finite')
         else if (.not. ieee_is_finite(parts%mass(k))) then
            ! finiteness before the sign: a NaN compared traps in debug_checks builds
            call fault('PartType0/Masses', k, 'must be finite and > 0')
         else if (parts%mass(k) <= 0.0_dp) then
            call fault('PartType0/Masses', k, 'must be finite and > 0')
         else if (gas) then
            if (.not. ieee_is_finite(parts%u(k))) then
               call fault('PartType0/InternalEnergy', k, 'must be finite and >= 0')
            else if (parts%u(k) < 0.0_dp) then
               call fault('PartType0/InternalEnergy', k, 'must be finite and >= 0')
            else if (.not. ieee_is_finite(parts%h(k))) then
               call fault('PartType0/SmoothingLength', k, 'must be finite and >= 0')
            else if (parts%h(k) < 0.0_dp) then
               call fault('PartType0/SmoothingLength', k, 'must be finite and >= 0')
            end if
         end if
         if (ierr /= 0) return
      end do
      allocate (order(n))
      call sort_index(parts%id(1:n), order)
      do k = 2, n
         if (parts%id(order(k)) == parts%id(order(k - 1))) then
            call fault('PartType0/ParticleIDs', order(k), 'appears twice (IDs must be unique)')
            return
         end if
      end do
   contains
      subroutine fault(dataset, k, what)
         character(len=*), intent(in) :: dataset, what
         integer, intent(in) :: k
         character(len=24) :: id, row
         write (id, '(i0)') parts%id(k)
         write (row, '(i0)') k
         ierr = 2
         msg = dataset//' of particle ID '//trim(id)//' (row '//trim(row)//') '//what
      end subroutine fault
   end subroutine particles_check

end module snapshot
