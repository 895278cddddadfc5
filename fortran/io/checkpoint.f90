!> checkpoint: complete run state in one HDF5 file (snapshot layout plus a group
!! 'Checkpoint' with what a restart needs), written atomically. 'checkpoint_latest'
!! (a one-line text file, replaced atomically) names the newest one, so a run killed
!! while writing always restarts from a complete file. The particle fields of the group
!! are those of the table (particle_fields.f90) marked out_checkpoint; its attribute
!! 'Options' records every namelist option to full precision, so that a restart can
!! refuse changed physics. A write that fails (a full disk, a file-size limit) removes its
!! partial file and keeps the older checkpoints; only the newest `keep` are kept. A
!! restart reads the newest readable checkpoint (saying so when it skips a damaged one),
!! or the one named by run.restart_from.
module checkpoint
   use kinds, only: dp, i8
   use particles, only: particles_t, particles_allocate_sph, particles_has_family
   use particle_fields, only: out_checkpoint, family_base, family_sph, particle_field_table, f_dudt, f_acc_force, &
                              f_acc_sph, f_acc_grav
   use accretion, only: accretion_record_t, accretion_append
   use snapshot, only: snapshot_header_t, snapshot_write, snapshot_read, fields_write, fields_read
   use io_hdf5
   use file_utils, only: rename_file, file_exists, remove_file, list_directory
   use version, only: code_version, code_source
   use sorting, only: sort_index
   use, intrinsic :: ieee_arithmetic, only: ieee_is_finite
   implicit none
   private

   !> the scalar state of a run at a synchronisation point
   type, public :: run_state_t
      real(dp) :: time = 0.0_dp              !< code units since the start
      integer :: next_output = 0             !< index of the next snap_NNNN.h5
      integer :: sync_index = 0              !< synchronisation intervals completed
      integer(i8) :: steps = 0
      integer(i8) :: particle_updates = 0
      !> what the scene carries across a restart (scene_t%memory_pack), if anything
      real(dp), allocatable :: scene_memory(:)
   end type run_state_t

   !> the names of checkpoint files, checkpoint_NNNN.h5 with NNNN the synchronisation index
   character(len=*), parameter :: prefix = 'checkpoint_', suffix = '.h5'
   !> the dataset of run_state_t%scene_memory in the group 'Checkpoint'
   character(len=*), parameter :: scene_memory_name = 'SceneMemory'
   !> the attribute of particles_t%level_interval, the interval the levels halve
   character(len=*), parameter :: level_interval_name = 'LevelInterval'

   public :: checkpoint_write, checkpoint_read

contains

   !> write the checkpoint of state (parts is not changed; inout, target: the field
   !! table's accessor points into it) with the options record, then keep only the newest
   !! `keep` checkpoints. ierr /= 0 with msg naming the file on failure (nothing is left of
   !! the failed file, and the older checkpoints stay)
   subroutine checkpoint_write(dir, header, parts, record, state, options_text, keep, ierr, msg)
      character(len=*), intent(in) :: dir, options_text
      type(snapshot_header_t), intent(in) :: header
      type(particles_t), intent(inout), target :: parts
      type(accretion_record_t), intent(in) :: record
      type(run_state_t), intent(in) :: state
      integer, intent(in) :: keep
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      character(len=:), allocatable :: name, path, tmp
      integer(hid_t) :: file_id, group
      integer :: status, unit, n

      msg = ''
      name = checkpoint_name(state%sync_index)
      path = trim(dir)//'/'//name
      tmp = path//'.part'
      call snapshot_write(tmp, header, parts, ierr)
      if (ierr /= 0) then
         msg = 'cannot write '//path//' (disk full or a file-size limit?); the older checkpoints are kept'
         return
      end if
      call h5_open_rw(tmp, file_id, ierr)
      if (ierr == 0) call h5_group_create(file_id, 'Checkpoint', group, ierr)
      if (ierr == 0) then
         n = parts%n
         call h5_attr_write(group, 'Time', state%time, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'NextOutput', state%next_output, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'SyncIndex', state%sync_index, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, level_interval_name, parts%level_interval, status); ierr = max(ierr, abs(status))
         call h5_attr_write(group, 'Counters', [state%steps, state%particle_updates], status)
         ierr = max(ierr, abs(status))
         call h5_attr_write_string(group, 'Options', options_text, status); ierr = max(ierr, abs(status))
         call h5_attr_write_string(group, 'CodeVersion', 'tdek '//code_version//' ('//code_source//')', status)
         ierr = max(ierr, abs(status))
         call fields_write(group, parts, out_checkpoint, family_base, n, ierr)
         call h5_attr_write(group, 'NumAccreted', record%n, status); ierr = max(ierr, abs(status))
         if (n > 0 .and. particles_has_family(parts, family_sph)) &
            call fields_write(group, parts, out_checkpoint, family_sph, n, ierr)
         if (record%n > 0) then
            call h5_dset_write(group, 'AccretedIDs', record%ids(1:record%n), '', '', status)
            ierr = max(ierr, abs(status))
            call h5_dset_write(group, 'AccretedMasses', record%masses(1:record%n), '', '', status)
            ierr = max(ierr, abs(status))
            call h5_dset_write(group, 'AccretedTimes', record%times(1:record%n), '', '', status)
            ierr = max(ierr, abs(status))
         end if
         if (allocated(state%scene_memory)) then
            if (size(state%scene_memory) > 0) then
               call h5_dset_write(group, scene_memory_name, state%scene_memory, '', &
                                  'what the scene carries across a restart (e.g. the freeze test''s history)', status)
               ierr = max(ierr, abs(status))
            end if
         end if
         call h5_group_close(group, status)
      end if
      call h5_close(file_id, status)
      if (ierr == 0) ierr = abs(status)
      if (ierr == 0) call rename_file(tmp, path, ierr)
      if (ierr /= 0) then
         call remove_file(tmp, status)
         msg = 'cannot write '//path//' (disk full or a file-size limit?); the older checkpoints are kept'
         return
      end if
      open (newunit=unit, file=trim(dir)//'/checkpoint_latest.tmp', status='replace', action='write', iostat=ierr)
      if (ierr == 0) write (unit, '(a)', iostat=ierr) name
      if (ierr == 0) close (unit, iostat=ierr)
      if (ierr == 0) call rename_file(trim(dir)//'/checkpoint_latest.tmp', trim(dir)//'/checkpoint_latest', ierr)
      if (ierr /= 0) then
         call remove_file(trim(dir)//'/checkpoint_latest.tmp', status)
         msg = 'cannot write '//trim(dir)//'/checkpoint_latest (disk full?)'
         return
      end if
      call prune(dir, keep)
   end subroutine checkpoint_write

   !> the state of a checkpoint of dir: the one named `from` (a file name in dir), or else
   !! the newest readable one (checkpoint_latest first, then the others from the newest
   !! down, each skip reported on stdout). options_text: the record it was written with.
   !! ierr = 2 when there is none to read. The SPH fields read are those of the scene's
   !! features recorded in parts (particles.f90 particles_allocate_sph); with
   !! layout_from_file, those the checkpoint holds (a reader without a scene)
   subroutine checkpoint_read(dir, from, parts, record, state, options_text, ierr, msg, layout_from_file)
      character(len=*), intent(in) :: dir, from
      type(particles_t), intent(inout), target :: parts
      type(accretion_record_t), intent(inout) :: record
      type(run_state_t), intent(out) :: state
      character(len=:), allocatable, intent(out) :: options_text
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      logical, intent(in), optional :: layout_from_file
      character(len=256) :: latest
      character(len=:), allocatable :: names, first
      integer, allocatable :: indices(:)
      integer :: unit, status, k
      logical :: from_file

      from_file = .false.
      if (present(layout_from_file)) from_file = layout_from_file
      msg = ''
      options_text = ''
      if (len_trim(from) > 0) then
         call read_one(trim(dir)//'/'//trim(from), parts, record, state, options_text, from_file, ierr, msg)
         if (ierr /= 0) then
            ierr = 2
            msg = 'run.restart_from = '''//trim(from)//''': '//trim(msg)
         end if
         return
      end if
      first = ''
      open (newunit=unit, file=trim(dir)//'/checkpoint_latest', status='old', action='read', iostat=status)
      if (status == 0) then
         read (unit, '(a)', iostat=status) latest
         close (unit)
         if (status == 0) first = trim(latest)
      end if
      call list_directory(dir, names, status)
      call checkpoint_indices(names, indices)
      ierr = 2
      msg = 'run.restart: no readable checkpoint in '//trim(dir)
      if (len(first) > 0) then
         call read_one(trim(dir)//'/'//first, parts, record, state, options_text, from_file, ierr, msg)
         if (ierr == 0) return
         write (*, '(a)') 'tdek: '//trim(msg)//'; trying the older checkpoints'
      end if
      do k = size(indices), 1, -1
         if (checkpoint_name(indices(k)) == first) cycle
         call read_one(trim(dir)//'/'//checkpoint_name(indices(k)), parts, record, state, options_text, from_file, &
                       ierr, msg)
         if (ierr == 0) then
            write (*, '(a)') 'tdek: restarting from '//checkpoint_name(indices(k))
            return
         end if
         write (*, '(a)') 'tdek: '//trim(msg)
      end do
      ierr = 2
      msg = 'run.restart: no readable checkpoint in '//trim(dir)
   end subroutine checkpoint_read

   !> one checkpoint file; ierr /= 0 with msg when it cannot be read completely
   subroutine read_one(path, parts, record, state, options_text, layout_from_file, ierr, msg)
      character(len=*), intent(in) :: path
      type(particles_t), intent(inout), target :: parts
      type(accretion_record_t), intent(inout) :: record
      type(run_state_t), intent(out) :: state
      character(len=:), allocatable, intent(inout) :: options_text
      logical, intent(in) :: layout_from_file
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      integer(hid_t) :: file_id, group
      integer :: status, k, n_acc
      integer(i8) :: counters(2)
      integer(hsize_t) :: dims(2)
      integer :: rank
      logical :: is_integer
      integer(i8), allocatable :: ids(:)
      real(dp), allocatable :: masses(:), times(:)
      real(dp) :: time
      character(len=65536) :: text

      msg = ''
      if (.not. file_exists(path)) then
         ierr = 2
         msg = path//': not found'
         return
      end if
      call snapshot_read(path, parts, time, ierr, msg)
      if (ierr /= 0) then
         msg = path//': unreadable ('//trim(msg)//')'
         return
      end if
      call h5_open_read(path, file_id, ierr)
      call h5_group_open(file_id, 'Checkpoint', group, ierr)
      if (ierr /= 0) then
         msg = trim(path)//': no Checkpoint group'
         call h5_close(file_id, status)
         return
      end if
      call h5_attr_read(group, 'Time', state%time, status); ierr = max(ierr, abs(status))
      call h5_attr_read(group, 'NextOutput', state%next_output, status); ierr = max(ierr, abs(status))
      call h5_attr_read(group, 'SyncIndex', state%sync_index, status); ierr = max(ierr, abs(status))
      call h5_attr_read(group, 'Counters', counters, status); ierr = max(ierr, abs(status))
      ! values tested for finiteness before any comparison (a NaN compared traps in
      ! debug_checks builds)
      if (.not. ieee_is_finite(state%time)) ierr = max(ierr, 1)
      ! checkpoints before engine 0.6.3 lack it: the first interval keeps the levels as they are
      parts%level_interval = 0.0_dp
      if (h5_attr_exists(group, level_interval_name)) then
         call h5_attr_read(group, level_interval_name, parts%level_interval, status); ierr = max(ierr, abs(status))
         if (status == 0) then
            if (.not. ieee_is_finite(parts%level_interval)) then
               ierr = max(ierr, 1)
            else if (parts%level_interval < 0.0_dp) then
               ierr = max(ierr, 1)
            end if
         end if
      end if
      call h5_attr_read_string(group, 'Options', text, status); ierr = max(ierr, abs(status))
      options_text = trim(text)
      state%steps = counters(1)
      state%particle_updates = counters(2)
      if (parts%n > 0) then
         call fields_read(group, parts, out_checkpoint, family_base, .true., ierr)
         ! a checkpoint of an SPH scene holds its SPH fields (written together)
         if (h5_link_exists(group, trim(particle_field_table(f_dudt)%dataset))) then
            if (layout_from_file) then
               ! the hole flow's field is not written (out_none); the two parts of the
               ! SPH and self-gravity acceleration are those of a relativistic scene
               call particles_allocate_sph(parts, .false., &
                                           .not. h5_link_exists(group, trim(particle_field_table(f_acc_force)%dataset)))
            else
               call particles_allocate_sph(parts)
            end if
            if (allocated(parts%acc_force) .and. &
                .not. h5_link_exists(group, trim(particle_field_table(f_acc_force)%dataset))) then
               ! a checkpoint of an engine before 0.6.5 holds the two parts of the sum
               call read_force_parts(group, parts, ierr)
               call fields_read(group, parts, out_checkpoint, family_sph, .true., ierr, skip=[f_acc_force])
            else
               call fields_read(group, parts, out_checkpoint, family_sph, .true., ierr)
            end if
         end if
      end if
      call h5_attr_read(group, 'NumAccreted', n_acc, status); ierr = max(ierr, abs(status))
      record%n = 0
      record%mass_total = 0.0_dp
      if (n_acc > 0) then
         allocate (ids(n_acc), masses(n_acc), times(n_acc))
         call h5_dset_read(group, 'AccretedIDs', ids, status); ierr = max(ierr, abs(status))
         call h5_dset_read(group, 'AccretedMasses', masses, status); ierr = max(ierr, abs(status))
         call h5_dset_read(group, 'AccretedTimes', times, status); ierr = max(ierr, abs(status))
         do k = 1, n_acc
            call accretion_append(record, ids(k), masses(k), times(k))
         end do
      end if
      if (h5_link_exists(group, scene_memory_name)) then
         call h5_dset_shape(group, scene_memory_name, rank, dims, is_integer, status)
         if (status /= 0 .or. rank /= 1 .or. is_integer) then
            ierr = max(ierr, 1)
         else
            allocate (state%scene_memory(dims(1)))
            call h5_dset_read(group, scene_memory_name, state%scene_memory, status); ierr = max(ierr, abs(status))
         end if
      end if
      call h5_group_close(group, status)
      call h5_close(file_id, status)
      if (ierr /= 0) msg = trim(path)//': unreadable or incomplete'
   end subroutine read_one

   !> acc_force of parts from the SPH and self-gravity accelerations of an older
   !! checkpoint's group (their sum, in the order the engine summed them); ierr > 0 when
   !! either is missing or not (3, n)
   subroutine read_force_parts(group, parts, ierr)
      integer(hid_t), intent(in) :: group
      type(particles_t), intent(inout) :: parts
      integer, intent(inout) :: ierr
      real(dp), allocatable :: acc_sph(:, :), acc_grav(:, :)
      integer(hsize_t) :: dims(2)
      integer :: rank, status, f, which
      logical :: is_integer
      allocate (acc_sph(3, parts%n), acc_grav(3, parts%n))
      do which = 1, 2
         f = merge(f_acc_sph, f_acc_grav, which == 1)
         status = 1
         if (h5_link_exists(group, trim(particle_field_table(f)%dataset))) &
            call h5_dset_shape(group, trim(particle_field_table(f)%dataset), rank, dims, is_integer, status)
         if (status == 0) then
            if (rank /= 2 .or. dims(1) /= 3 .or. dims(2) /= parts%n .or. is_integer) status = 2
         end if
         if (status == 0 .and. which == 1) call h5_dset_read(group, trim(particle_field_table(f)%dataset), acc_sph, status)
         if (status == 0 .and. which == 2) call h5_dset_read(group, trim(particle_field_table(f)%dataset), acc_grav, status)
         ierr = max(ierr, abs(status))
      end do
      if (ierr == 0) parts%acc_force(:, 1:parts%n) = acc_sph + acc_grav
   end subroutine read_force_parts

   !> checkpoint_NNNN.h5
   pure function checkpoint_name(index) result(name)
      integer, intent(in) :: index
      character(len=:), allocatable :: name
      character(len=32) :: buf
      write (buf, '(a,i4.4,a)') prefix, index, suffix
      name = trim(buf)
   end function checkpoint_name

   !> the indices of the checkpoint files among names (newline-separated), ascending
   subroutine checkpoint_indices(names, indices)
      character(len=*), intent(in) :: names
      integer, allocatable, intent(out) :: indices(:)
      integer :: start, stop_at, number, ios, n
      integer, allocatable :: order(:)
      character(len=:), allocatable :: name
      allocate (indices(0))
      start = 1
      do while (start <= len(names))
         stop_at = index(names(start:), achar(10)) + start - 1
         if (stop_at < start) stop_at = len(names) + 1
         name = names(start:stop_at - 1)
         start = stop_at + 1
         n = len(name)
         if (n <= len(prefix) + len(suffix)) cycle
         if (name(1:len(prefix)) /= prefix .or. name(n - len(suffix) + 1:) /= suffix) cycle
         if (verify(name(len(prefix) + 1:n - len(suffix)), '0123456789') /= 0) cycle
         read (name(len(prefix) + 1:n - len(suffix)), *, iostat=ios) number
         if (ios /= 0) cycle
         indices = [indices, number]
      end do
      allocate (order(size(indices)))
      call sort_index(real(indices, dp), order)
      indices = indices(order)
   end subroutine checkpoint_indices

   !> remove all but the newest `keep` checkpoints of dir
   subroutine prune(dir, keep)
      character(len=*), intent(in) :: dir
      integer, intent(in) :: keep
      character(len=:), allocatable :: names
      integer, allocatable :: indices(:)
      integer :: status, k
      call list_directory(dir, names, status)
      if (status /= 0) return
      call checkpoint_indices(names, indices)
      do k = 1, size(indices) - keep
         call remove_file(trim(dir)//'/'//checkpoint_name(indices(k)), status)
      end do
   end subroutine prune

end module checkpoint
