!> options: the registry of namelist options. Each module that owns options declares
!! each key once, with the variable it fills, its default, its range or choices, its unit
!! and one line of documentation (add_real, add_int, add_logical, add_string). From that
!! one declaration this module
!!   - reads a namelist file (its own strict reader: a duplicate group, an unknown group
!!     or key, a key given twice, an unquoted string, a binary or non-namelist file are
!!     refused with a message naming the line and group.key; '/' and '&end' both close a
!!     group) and `--set group.key=value` overrides,
!!   - checks types and ranges (check_range writes both the message and the documented
!!     range from the same bounds, so they cannot drift apart),
!!   - writes the resolved values (`--check`, run_parameters.txt), a full-precision record
!!     (the restart comparison), the README's namelist table (`--doc`) and a JSON
!!     description for Python (`--options-json`).
!! Pointers into the owners' option types live only while the registry does: build it,
!! use it and drop it in one routine (io/params.f90).
module options
   use, intrinsic :: ieee_arithmetic, only: ieee_is_finite
   use kinds, only: dp
   implicit none
   private

   integer, parameter, public :: value_len = 4096   !< the longest string value (a path)
   integer, parameter, public :: message_len = 1024
   integer, parameter, public :: record_len = value_len + 64   !< one 'group.key = value' record line
   integer, parameter :: group_len = 16, key_len = 32, text_len = 64, doc_len = 700, max_choices = 12
   integer, parameter :: kind_real = 1, kind_int = 2, kind_logical = 3, kind_string = 4
   character(len=*), parameter :: kind_names(4) = [character(len=7) :: 'real', 'integer', 'logical', 'string']
   character(len=*), parameter :: identifier_chars = &
      'abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_'
   character, parameter :: tab = achar(9), newline = achar(10), carriage_return = achar(13)

   type :: option_t
      character(len=group_len) :: group = ''
      character(len=key_len) :: key = ''
      integer :: kind = 0
      real(dp), pointer :: r => null()
      integer, pointer :: i => null()
      logical, pointer :: l => null()
      character(len=:), pointer :: s => null()
      character(len=text_len) :: default = ''
      character(len=text_len) :: lower = '', upper = ''   !< bounds as documented ('' = none)
      logical :: lower_open = .false., upper_open = .false.
      character(len=key_len) :: choices(max_choices) = ''
      integer :: n_choices = 0
      character(len=text_len) :: unit = ''
      character(len=doc_len) :: doc = ''
      logical :: physics = .true.   !< changes the physics or the meaning of the outputs
      logical :: given = .false.    !< set by the file or an override
   end type option_t

   type, public :: option_registry_t
      type(option_t), allocatable :: items(:)
      integer :: n = 0
   contains
      procedure :: add_real, add_int, add_logical, add_string
      procedure :: find => registry_find
      procedure :: given => registry_given
   end type option_registry_t

   public :: options_read_file, options_apply_override, options_check_ranges, options_write, &
             options_write_record, options_write_doc, options_write_json, options_compare_record, &
             options_free_keys, option_fail, format_real, int_text, join_names, lower_case

contains

   ! ---------------------------------------------------------------- declaration

   !> a real option; bounds are texts (ge/gt: lower, le/lt: upper), as documented
   subroutine add_real(reg, group, key, var, default, doc, unit, ge, gt, le, lt, physics)
      class(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: group, key, default, doc
      real(dp), target, intent(inout) :: var
      character(len=*), intent(in), optional :: unit, ge, gt, le, lt
      logical, intent(in), optional :: physics
      type(option_t), pointer :: item
      call new_item(reg, group, key, kind_real, default, doc, unit, physics, item)
      item%r => var
      call set_bounds(item, ge, gt, le, lt)
      call set_default(item)
   end subroutine add_real

   !> an integer option; bounds as for add_real
   subroutine add_int(reg, group, key, var, default, doc, unit, ge, le, physics)
      class(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: group, key, default, doc
      integer, target, intent(inout) :: var
      character(len=*), intent(in), optional :: unit, ge, le
      logical, intent(in), optional :: physics
      type(option_t), pointer :: item
      call new_item(reg, group, key, kind_int, default, doc, unit, physics, item)
      item%i => var
      call set_bounds(item, ge, le=le)
      call set_default(item)
   end subroutine add_int

   subroutine add_logical(reg, group, key, var, default, doc, physics)
      class(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: group, key, default, doc
      logical, target, intent(inout) :: var
      logical, intent(in), optional :: physics
      type(option_t), pointer :: item
      call new_item(reg, group, key, kind_logical, default, doc, physics=physics, item=item)
      item%l => var
      call set_default(item)
   end subroutine add_logical

   !> a string option (given quoted in the file); choices, when present, are the only
   !! values allowed (compared exactly)
   subroutine add_string(reg, group, key, var, default, doc, choices, physics)
      class(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: group, key, default, doc
      character(len=*), target, intent(inout) :: var
      character(len=*), intent(in), optional :: choices(:)
      logical, intent(in), optional :: physics
      type(option_t), pointer :: item
      call new_item(reg, group, key, kind_string, default, doc, physics=physics, item=item)
      item%s => var
      if (present(choices)) then
         item%n_choices = size(choices)
         item%choices(1:size(choices)) = choices
      end if
      call set_default(item)
   end subroutine add_string

   subroutine new_item(reg, group, key, kind, default, doc, unit, physics, item)
      class(option_registry_t), intent(inout), target :: reg
      character(len=*), intent(in) :: group, key, default, doc
      integer, intent(in) :: kind
      character(len=*), intent(in), optional :: unit
      logical, intent(in), optional :: physics
      type(option_t), pointer, intent(out) :: item
      type(option_t), allocatable :: grown(:)
      if (.not. allocated(reg%items)) allocate (reg%items(64))
      if (reg%n == size(reg%items)) then
         allocate (grown(2*size(reg%items)))
         grown(1:reg%n) = reg%items(1:reg%n)
         call move_alloc(grown, reg%items)
      end if
      reg%n = reg%n + 1
      item => reg%items(reg%n)
      item%group = group
      item%key = key
      item%kind = kind
      item%default = default
      item%doc = doc
      if (present(unit)) item%unit = unit
      if (present(physics)) item%physics = physics
   end subroutine new_item

   subroutine set_bounds(item, ge, gt, le, lt)
      type(option_t), intent(inout) :: item
      character(len=*), intent(in), optional :: ge, gt, le, lt
      if (present(ge)) item%lower = ge
      if (present(gt)) then
         item%lower = gt
         item%lower_open = .true.
      end if
      if (present(le)) item%upper = le
      if (present(lt)) then
         item%upper = lt
         item%upper_open = .true.
      end if
   end subroutine set_bounds

   !> the default goes through the same conversion as a value from the file
   subroutine set_default(item)
      type(option_t), intent(inout) :: item
      integer :: ierr
      character(len=message_len) :: msg
      ierr = 0
      msg = ''
      call assign_value(item, trim(item%default), item%kind == kind_string, ierr, msg)
      if (ierr /= 0) error stop 'options: a default does not convert (programming error): '//trim(msg)
   end subroutine set_default

   integer function registry_find(reg, group, key) result(index)
      class(option_registry_t), intent(in) :: reg
      character(len=*), intent(in) :: group, key
      integer :: k
      index = 0
      do k = 1, reg%n
         if (reg%items(k)%group == group .and. reg%items(k)%key == key) then
            index = k
            return
         end if
      end do
   end function registry_find

   !> whether group.key was set by the file or an override (rather than defaulted)
   logical function registry_given(reg, group, key)
      class(option_registry_t), intent(in) :: reg
      character(len=*), intent(in) :: group, key
      integer :: k
      k = reg%find(group, key)
      registry_given = .false.
      if (k > 0) registry_given = reg%items(k)%given
   end function registry_given

   ! ---------------------------------------------------------------- reading

   !> read a namelist file into the registry; ierr = 2 and msg on any fault
   subroutine options_read_file(reg, path, ierr, msg)
      type(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: path
      character(len=:), allocatable :: file
      integer, intent(out) :: ierr
      character(len=*), intent(out) :: msg
      character(len=:), allocatable :: text
      integer :: unit, ios, size_bytes, k, c
      logical :: exists
      ierr = 0
      msg = ''
      file = trim(path)
      inquire (file=file, exist=exists)
      if (.not. exists) then
         call option_fail('namelist file '//file//': not found', ierr, msg)
         return
      end if
      open (newunit=unit, file=file, access='stream', form='unformatted', status='old', action='read', iostat=ios)
      if (ios /= 0) then
         call option_fail('namelist file '//file//': cannot be opened', ierr, msg)
         return
      end if
      inquire (unit=unit, size=size_bytes)
      allocate (character(len=max(size_bytes, 0)) :: text)
      if (size_bytes > 0) read (unit, iostat=ios) text
      close (unit)
      if (ios /= 0 .or. size_bytes < 0) then
         call option_fail('namelist file '//file//': cannot be read', ierr, msg)
         return
      end if
      do k = 1, len(text)
         c = iachar(text(k:k))
         if ((c < 32 .and. c /= 9 .and. c /= 10 .and. c /= 13) .or. c == 127) then
            call option_fail('namelist file '//file//': not a text file (a control byte at offset '// &
                             int_text(k - 1)//')', ierr, msg)
            return
         end if
      end do
      call parse_namelist(reg, text, 'namelist file '//file, ierr, msg)
   end subroutine options_read_file

   !> the groups &name ... / (or &end) of a namelist text
   subroutine parse_namelist(reg, text, source, ierr, msg)
      type(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: text, source
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=group_len), allocatable :: seen(:)
      character(len=:), allocatable :: group, name, value
      integer :: pos, line, n, start
      logical :: quoted
      n = len(text)
      pos = 1
      line = 1
      group = ''
      allocate (seen(0))
      do while (pos <= n .and. ierr == 0)
         select case (text(pos:pos))
         case (' ', tab, carriage_return, ',')
            pos = pos + 1
         case (newline)
            line = line + 1
            pos = pos + 1
         case ('!')
            do while (pos <= n)
               if (text(pos:pos) == newline) exit
               pos = pos + 1
            end do
         case ('&', '$')
            start = pos + 1
            call scan_identifier(text, start, pos)
            name = lower_case(text(start:pos - 1))
            if (name == 'end') then
               if (len(group) == 0) call option_fail(source//', line '//int_text(line)// &
                                                     ': &end outside a group', ierr, msg)
               group = ''
            else if (len(name) == 0) then
               call option_fail(source//', line '//int_text(line)//': a group name must follow ''&''', ierr, msg)
            else if (len(group) > 0) then
               call option_fail(source//', line '//int_text(line)//': &'//group//' is not closed with ''/'' '// &
                                'before &'//name, ierr, msg)
            else if (.not. has_group(reg, name)) then
               call option_fail('unknown namelist group &'//text(start:pos - 1)//'; allowed: '// &
                                group_list(reg), ierr, msg)
            else if (any(seen == name)) then
               call option_fail(source//', line '//int_text(line)//': &'//name//' appears twice; '// &
                                'give each group once', ierr, msg)
            else
               seen = [character(len=group_len) :: seen, name]
               group = name
            end if
         case ('/')
            if (len(group) == 0) call option_fail(source//', line '//int_text(line)// &
                                                  ': ''/'' outside a group', ierr, msg)
            group = ''
            pos = pos + 1
         case default
            if (len(group) == 0) then
               call option_fail(source//', line '//int_text(line)//': text outside a &group ... / block ("'// &
                                snippet(text, pos)//'"); not a namelist file?', ierr, msg)
               exit
            end if
            start = pos
            call scan_identifier(text, start, pos)
            if (pos == start) then
               call option_fail(source//', line '//int_text(line)//': unexpected "'//snippet(text, pos)// &
                                '" in &'//group, ierr, msg)
               exit
            end if
            name = lower_case(text(start:pos - 1))
            call skip_blanks(text, pos, line)
            if (pos > n) then
               call option_fail(group//'.'//name//': expected ''='' and a value', ierr, msg)
               exit
            end if
            if (text(pos:pos) /= '=') then
               if (reg%find(group, name) == 0) then
                  call unknown_key(reg, group, name, ierr, msg)
               else
                  call option_fail(group//'.'//name//': expected ''='' after the key (line '// &
                                   int_text(line)//')', ierr, msg)
               end if
               exit
            end if
            pos = pos + 1
            call skip_blanks(text, pos, line)
            call scan_value(text, pos, value, quoted, ierr, msg)
            if (ierr /= 0) then
               msg = group//'.'//name//': '//trim(msg)
               exit
            end if
            call set_value(reg, group, name, value, quoted, .false., ierr, msg)
         end select
      end do
      if (ierr == 0 .and. len(group) > 0) call option_fail(source//': &'//group//' is not closed with ''/''', ierr, msg)
   end subroutine parse_namelist

   !> one `--set group.key=value` item, after the file (it may replace a value given there)
   subroutine options_apply_override(reg, item, ierr, msg)
      type(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: item
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=:), allocatable :: group, name, value
      integer :: dot, equals, pos, line
      logical :: quoted
      if (ierr /= 0) return
      dot = index(item, '.')
      equals = index(item, '=')
      if (dot < 2 .or. equals < dot + 2) then
         call option_fail('--set '//trim(item)//': expected group.key=value', ierr, msg)
         return
      end if
      group = lower_case(item(1:dot - 1))
      name = lower_case(trim(adjustl(item(dot + 1:equals - 1))))
      if (.not. has_group(reg, group)) then
         call option_fail('--set '//trim(item)//': unknown namelist group '//group//'; allowed: '// &
                          group_list(reg), ierr, msg)
         return
      end if
      pos = equals + 1
      line = 1
      call skip_blanks(item, pos, line)
      call scan_value(item, pos, value, quoted, ierr, msg)
      if (ierr /= 0) then
         msg = '--set '//trim(item)//': '//trim(msg)
         return
      end if
      call set_value(reg, group, name, value, quoted, .true., ierr, msg)
   end subroutine options_apply_override

   subroutine unknown_key(reg, group, name, ierr, msg)
      type(option_registry_t), intent(in) :: reg
      character(len=*), intent(in) :: group, name
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=:), allocatable :: keys
      integer :: k
      keys = ''
      do k = 1, reg%n
         if (reg%items(k)%group /= group) cycle
         if (len(keys) > 0) keys = keys//', '
         keys = keys//trim(reg%items(k)%key)
      end do
      call option_fail(group//'.'//name//': unknown key; allowed: '//keys, ierr, msg)
   end subroutine unknown_key

   subroutine set_value(reg, group, name, value, quoted, replace, ierr, msg)
      type(option_registry_t), intent(inout) :: reg
      character(len=*), intent(in) :: group, name, value
      logical, intent(in) :: quoted, replace
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      integer :: k
      k = reg%find(group, name)
      if (k == 0) then
         call unknown_key(reg, group, name, ierr, msg)
         return
      end if
      if (reg%items(k)%given .and. .not. replace) then
         call option_fail(group//'.'//name//': given twice', ierr, msg)
         return
      end if
      call assign_value(reg%items(k), value, quoted, ierr, msg)
      reg%items(k)%given = .true.
   end subroutine set_value

   !> convert the text of a value into the option's variable
   subroutine assign_value(item, value, quoted, ierr, msg)
      type(option_t), intent(inout) :: item
      character(len=*), intent(in) :: value
      logical, intent(in) :: quoted
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=:), allocatable :: name, shown
      integer :: ios
      name = trim(item%group)//'.'//trim(item%key)
      shown = value
      if (quoted) shown = ''''//value//''''
      if (item%kind /= kind_string .and. quoted) then
         call option_fail(name//' = '//shown//': a '//trim(kind_names(item%kind))//' is expected, not a string', &
                          ierr, msg)
         return
      end if
      select case (item%kind)
      case (kind_real)
         read (value, *, iostat=ios) item%r
         if (ios /= 0 .or. verify(value, '0123456789+-.eEdD') /= 0) &
            call option_fail(name//' = '//shown//': a real number is expected', ierr, msg)
      case (kind_int)
         read (value, *, iostat=ios) item%i
         if (ios /= 0 .or. verify(value, '0123456789+-') /= 0) &
            call option_fail(name//' = '//shown//': an integer is expected', ierr, msg)
      case (kind_logical)
         select case (lower_case(value))
         case ('.true.', '.t.', 't', 'true')
            item%l = .true.
         case ('.false.', '.f.', 'f', 'false')
            item%l = .false.
         case default
            call option_fail(name//' = '//shown//': a logical is expected (.true. or .false.)', ierr, msg)
         end select
      case (kind_string)
         if (.not. quoted) then
            call option_fail(name//' = '//value//': strings must be quoted, e.g. '//trim(item%key)//' = '''// &
                             value//'''', ierr, msg)
         else if (len(value) > len(item%s)) then
            call option_fail(name//': longer than '//int_text(len(item%s))//' characters', ierr, msg)
         else
            item%s = value
         end if
      end select
   end subroutine assign_value

   subroutine scan_identifier(text, start, pos)
      character(len=*), intent(in) :: text
      integer, intent(in) :: start
      integer, intent(out) :: pos
      pos = start
      do while (pos <= len(text))
         if (index(identifier_chars, text(pos:pos)) == 0) exit
         pos = pos + 1
      end do
   end subroutine scan_identifier

   subroutine skip_blanks(text, pos, line)
      character(len=*), intent(in) :: text
      integer, intent(inout) :: pos, line
      do while (pos <= len(text))
         if (text(pos:pos) == newline) then
            line = line + 1
         else if (index(' '//tab//carriage_return, text(pos:pos)) == 0) then
            exit
         end if
         pos = pos + 1
      end do
   end subroutine skip_blanks

   !> a quoted string ('' or "" inside stands for one quote) or a bare token
   subroutine scan_value(text, pos, value, quoted, ierr, msg)
      character(len=*), intent(in) :: text
      integer, intent(inout) :: pos
      character(len=:), allocatable, intent(out) :: value
      logical, intent(out) :: quoted
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character :: quote
      integer :: start
      value = ''
      quoted = .false.
      if (pos > len(text)) then
         call option_fail('no value after ''=''', ierr, msg)
         return
      end if
      quote = text(pos:pos)
      if (quote == '''' .or. quote == '"') then
         quoted = .true.
         pos = pos + 1
         do
            if (pos > len(text)) then
               call option_fail('the string is not closed with '//quote, ierr, msg)
               return
            end if
            if (text(pos:pos) == quote) then
               if (pos < len(text)) then
                  if (text(pos + 1:pos + 1) == quote) then
                     value = value//quote
                     pos = pos + 2
                     cycle
                  end if
               end if
               pos = pos + 1
               exit
            end if
            if (text(pos:pos) == newline) then
               call option_fail('the string is not closed with '//quote//' on its line', ierr, msg)
               return
            end if
            value = value//text(pos:pos)
            pos = pos + 1
         end do
      else
         start = pos
         do while (pos <= len(text))
            if (index(' ,/!&'//tab//newline//carriage_return, text(pos:pos)) > 0) exit
            pos = pos + 1
         end do
         value = text(start:pos - 1)
         if (len(value) == 0) call option_fail('no value after ''=''', ierr, msg)
      end if
   end subroutine scan_value

   logical function has_group(reg, group)
      type(option_registry_t), intent(in) :: reg
      character(len=*), intent(in) :: group
      integer :: k
      has_group = .false.
      do k = 1, reg%n
         if (reg%items(k)%group == group) has_group = .true.
      end do
   end function has_group

   !> the group names in the order of declaration, quoted and comma-separated
   function group_list(reg) result(text)
      type(option_registry_t), intent(in) :: reg
      character(len=:), allocatable :: text
      integer :: k
      text = ''
      do k = 1, reg%n
         if (k > 1) then
            if (reg%items(k)%group == reg%items(k - 1)%group) cycle
         end if
         if (index(text, ''''//trim(reg%items(k)%group)//'''') > 0) cycle
         if (len(text) > 0) text = text//', '
         text = text//''''//trim(reg%items(k)%group)//''''
      end do
   end function group_list

   ! ---------------------------------------------------------------- checking

   !> every option against its documented range or choices (reals must be finite)
   subroutine options_check_ranges(reg, ierr, msg)
      type(option_registry_t), intent(in) :: reg
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      integer :: k
      do k = 1, reg%n
         if (ierr /= 0) return
         call check_range(reg%items(k), ierr, msg)
      end do
   end subroutine options_check_ranges

   !> one option: the message says the value, and the allowed range exactly as documented
   subroutine check_range(item, ierr, msg)
      type(option_t), intent(in) :: item
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      character(len=:), allocatable :: name
      real(dp) :: x, bound
      logical :: ok
      name = trim(item%group)//'.'//trim(item%key)
      select case (item%kind)
      case (kind_real, kind_int)
         if (item%kind == kind_real) then
            x = item%r
            if (.not. ieee_is_finite(x)) then
               call option_fail(name//' = '//format_real(x)//': must be a finite number', ierr, msg)
               return
            end if
         else
            x = real(item%i, dp)
         end if
         ok = .true.
         if (len_trim(item%lower) > 0) then
            read (item%lower, *) bound
            ok = ok .and. merge(x > bound, x >= bound, item%lower_open)
         end if
         if (len_trim(item%upper) > 0) then
            read (item%upper, *) bound
            ok = ok .and. merge(x < bound, x <= bound, item%upper_open)
         end if
         if (.not. ok) call option_fail(name//' = '//value_text(item)//': '//range_text(item), ierr, msg)
      case (kind_string)
         if (item%n_choices > 0) then
            if (.not. any(item%choices(1:item%n_choices) == item%s)) &
               call option_fail(name//' = '''//trim(item%s)//''': must be one of '// &
                                join_names(item%choices(1:item%n_choices)), ierr, msg)
         end if
      end select
   end subroutine check_range

   !> 'must satisfy 0 < courant <= 1', 'must be > 0', 'must be one of ...' or ''
   function range_text(item) result(text)
      type(option_t), intent(in) :: item
      character(len=:), allocatable :: text
      character(len=2) :: lo_op, hi_op
      lo_op = merge('< ', '<=', item%lower_open)
      hi_op = merge('< ', '<=', item%upper_open)
      if (len_trim(item%lower) > 0 .and. len_trim(item%upper) > 0) then
         text = 'must satisfy '//trim(item%lower)//' '//trim(lo_op)//' '//trim(item%key)//' '// &
                trim(hi_op)//' '//trim(item%upper)
      else if (len_trim(item%lower) > 0) then
         text = 'must be '//trim(merge('> ', '>=', item%lower_open))//' '//trim(item%lower)
      else if (len_trim(item%upper) > 0) then
         text = 'must be '//trim(hi_op)//' '//trim(item%upper)
      else if (item%n_choices > 0) then
         text = 'one of '//join_names(item%choices(1:item%n_choices))
      else
         text = ''
      end if
   end function range_text

   ! ---------------------------------------------------------------- writing

   !> the resolved values, one group after the other ('&group', then 'key = value unit');
   !! `extra(group)` lines (derived values) may follow a group. This is the `--check`
   !! format that pytdek.engine.resolved_parameters reads.
   subroutine options_write(reg, unit, derived_group, derived_lines)
      type(option_registry_t), intent(in) :: reg
      integer, intent(in) :: unit
      character(len=*), intent(in), optional :: derived_group(:), derived_lines(:)
      character(len=*), parameter :: f_real = '(2x,a,t28,"= ",es14.7,1x,a)'
      character(len=*), parameter :: f_str = '(2x,a,t28,"= ''",a,"''",1x,a)'
      character(len=*), parameter :: f_int = '(2x,a,t28,"= ",i0,1x,a)'
      character(len=*), parameter :: f_log = '(2x,a,t28,"= ",l1,1x,a)'
      integer :: k, j
      do k = 1, reg%n
         associate (item => reg%items(k))
            if (k == 1) then
               write (unit, '(a)') '&'//trim(item%group)
            else if (item%group /= reg%items(k - 1)%group) then
               write (unit, '(a)') '&'//trim(item%group)
            end if
            select case (item%kind)
            case (kind_real)
               write (unit, f_real) trim(item%key), item%r, trim(item%unit)
            case (kind_int)
               write (unit, f_int) trim(item%key), item%i, trim(item%unit)
            case (kind_logical)
               write (unit, f_log) trim(item%key), item%l, trim(item%unit)
            case (kind_string)
               write (unit, f_str) trim(item%key), trim(item%s), trim(item%unit)
            end select
            if (.not. present(derived_group)) cycle
            if (k < reg%n) then
               if (reg%items(k + 1)%group == item%group) cycle
            end if
            do j = 1, size(derived_group)
               if (derived_group(j) == item%group) write (unit, '(2x,a)') trim(derived_lines(j))
            end do
         end associate
      end do
   end subroutine options_write

   !> 'group.key = value' with reals to full precision: the record a checkpoint keeps
   subroutine options_write_record(reg, lines)
      type(option_registry_t), intent(in) :: reg
      character(len=record_len), allocatable, intent(out) :: lines(:)
      integer :: k
      allocate (lines(reg%n))
      do k = 1, reg%n
         lines(k) = trim(reg%items(k)%group)//'.'//trim(reg%items(k)%key)//' = '//record_value(reg%items(k))
      end do
   end subroutine options_write_record

   !> the physics options whose values differ from a record (restart check):
   !! 'group.key (old -> new)' items, comma-separated; '' when they all match.
   !! Options missing from the record are reported as (absent -> new).
   function options_compare_record(reg, lines) result(diff)
      type(option_registry_t), intent(in) :: reg
      character(len=*), intent(in) :: lines(:)
      character(len=:), allocatable :: diff
      character(len=:), allocatable :: name, old, new
      integer :: k, j, eq
      diff = ''
      do k = 1, reg%n
         if (.not. reg%items(k)%physics) cycle
         name = trim(reg%items(k)%group)//'.'//trim(reg%items(k)%key)
         new = record_value(reg%items(k))
         old = '(absent)'
         do j = 1, size(lines)
            eq = index(lines(j), ' = ')
            if (eq == 0) cycle
            if (lines(j)(1:eq - 1) == name) then
               old = trim(lines(j)(eq + 3:))
               exit
            end if
         end do
         if (old /= new) then
            if (len(diff) > 0) diff = diff//', '
            diff = diff//name//' ('//old//' -> '//new//')'
         end if
      end do
   end function options_compare_record

   !> 'group.key, ...' of the options that are not physics (a restart may change them)
   function options_free_keys(reg) result(keys)
      type(option_registry_t), intent(in) :: reg
      character(len=:), allocatable :: keys
      integer :: k
      keys = ''
      do k = 1, reg%n
         if (reg%items(k)%physics) cycle
         if (len(keys) > 0) keys = keys//', '
         keys = keys//trim(reg%items(k)%group)//'.'//trim(reg%items(k)%key)
      end do
   end function options_free_keys

   !> the README's namelist table: | `group.key` | `default` | doc; range |
   subroutine options_write_doc(reg, unit)
      type(option_registry_t), intent(in) :: reg
      integer, intent(in) :: unit
      character(len=:), allocatable :: range, default
      integer :: k
      write (unit, '(a)') '| key | default | meaning |'
      write (unit, '(a)') '|---|---|---|'
      do k = 1, reg%n
         associate (item => reg%items(k))
            range = range_text(item)
            if (len(range) > 0) range = '; '//range
            default = trim(item%default)
            if (item%kind == kind_string) default = ''''//default//''''
            write (unit, '(a)') '| `'//trim(item%group)//'.'//trim(item%key)//'` | `'//default//'` | '// &
               table_escape(trim(item%doc)//range//unit_suffix(item))//' |'
         end associate
      end do
   end subroutine options_write_doc

   !> a JSON list of every option (Python reads defaults and ranges from it)
   subroutine options_write_json(reg, unit)
      type(option_registry_t), intent(in) :: reg
      integer, intent(in) :: unit
      character(len=:), allocatable :: choices
      integer :: k, j
      write (unit, '(a)') '['
      do k = 1, reg%n
         associate (item => reg%items(k))
            choices = ''
            do j = 1, item%n_choices
               if (j > 1) choices = choices//', '
               choices = choices//'"'//trim(item%choices(j))//'"'
            end do
            write (unit, '(a)') '  {"group": "'//trim(item%group)//'", "key": "'//trim(item%key)// &
               '", "type": "'//trim(kind_names(item%kind))//'", "default": '//json_default(item)// &
               ', "lower": '//json_bound(item%lower)//', "lower_open": '//json_logical(item%lower_open)// &
               ', "upper": '//json_bound(item%upper)//', "upper_open": '//json_logical(item%upper_open)// &
               ', "choices": ['//choices//'], "unit": "'//json_escape(trim(item%unit))// &
               '", "physics": '//json_logical(item%physics)//', "doc": "'//json_escape(trim(item%doc))//'"}'// &
               merge(',', ' ', k < reg%n)
         end associate
      end do
      write (unit, '(a)') ']'
   end subroutine options_write_json

   !> a table cell: '|' written as '\|'
   pure function table_escape(text) result(out)
      character(len=*), intent(in) :: text
      character(len=:), allocatable :: out
      integer :: k
      out = ''
      do k = 1, len(text)
         if (text(k:k) == '|') then
            out = out//'\|'
         else
            out = out//text(k:k)
         end if
      end do
   end function table_escape

   function unit_suffix(item) result(text)
      type(option_t), intent(in) :: item
      character(len=:), allocatable :: text
      text = ''
      if (len_trim(item%unit) > 0) text = ' [unit: '//trim(item%unit)//']'
   end function unit_suffix

   function json_default(item) result(text)
      type(option_t), intent(in) :: item
      character(len=:), allocatable :: text
      select case (item%kind)
      case (kind_string)
         text = '"'//json_escape(trim(item%default))//'"'
      case (kind_logical)
         text = json_logical(lower_case(trim(item%default)) == '.true.')
      case (kind_real)
         text = format_real_json(trim(item%default))
      case default
         text = trim(item%default)
      end select
   end function json_default

   !> a Fortran real literal (1.0e-4, 5, 1d3) as a JSON number, exactly as declared
   function format_real_json(literal) result(text)
      character(len=*), intent(in) :: literal
      character(len=:), allocatable :: text
      integer :: k
      text = literal
      k = scan(text, 'dD')
      if (k > 0) text(k:k) = 'e'
      if (text(1:1) == '.') text = '0'//text
   end function format_real_json

   function json_bound(bound) result(text)
      character(len=*), intent(in) :: bound
      character(len=:), allocatable :: text
      if (len_trim(bound) == 0) then
         text = 'null'
      else
         text = format_real_json(trim(bound))
      end if
   end function json_bound

   pure function json_logical(flag) result(text)
      logical, intent(in) :: flag
      character(len=:), allocatable :: text
      text = trim(merge('true ', 'false', flag))
   end function json_logical

   pure function json_escape(text) result(out)
      character(len=*), intent(in) :: text
      character(len=:), allocatable :: out
      integer :: k
      out = ''
      do k = 1, len(text)
         select case (text(k:k))
         case ('"', '\')
            out = out//'\'//text(k:k)
         case default
            out = out//text(k:k)
         end select
      end do
   end function json_escape

   function value_text(item) result(text)
      type(option_t), intent(in) :: item
      character(len=:), allocatable :: text
      select case (item%kind)
      case (kind_real)
         text = format_real(item%r)
      case (kind_int)
         text = int_text(item%i)
      case (kind_logical)
         text = trim(merge('.true. ', '.false.', item%l))
      case default
         text = ''''//trim(item%s)//''''
      end select
   end function value_text

   !> the value to full precision (reals: 17 significant digits)
   function record_value(item) result(text)
      type(option_t), intent(in) :: item
      character(len=:), allocatable :: text
      character(len=40) :: buf
      if (item%kind == kind_real) then
         write (buf, '(es25.17)') item%r
         text = trim(adjustl(buf))
      else
         text = value_text(item)
      end if
   end function record_value

   ! ---------------------------------------------------------------- helpers

   !> ierr = 2 with the message, unless an earlier fault is already recorded
   subroutine option_fail(text, ierr, msg)
      character(len=*), intent(in) :: text
      integer, intent(inout) :: ierr
      character(len=*), intent(inout) :: msg
      if (ierr /= 0) return
      ierr = 2
      msg = text
   end subroutine option_fail

   function format_real(x) result(text)
      real(dp), intent(in) :: x
      character(len=:), allocatable :: text
      character(len=32) :: buf
      write (buf, '(g0.8)') x
      text = trim(adjustl(buf))
   end function format_real

   pure function int_text(i) result(text)
      integer, intent(in) :: i
      character(len=:), allocatable :: text
      character(len=16) :: buf
      write (buf, '(i0)') i
      text = trim(buf)
   end function int_text

   !> 'a', 'b', 'c'
   pure function join_names(names) result(text)
      character(len=*), intent(in) :: names(:)
      character(len=:), allocatable :: text
      integer :: k
      text = ''''//trim(names(1))//''''
      do k = 2, size(names)
         text = text//', '''//trim(names(k))//''''
      end do
   end function join_names

   pure function lower_case(text) result(out)
      character(len=*), intent(in) :: text
      character(len=len(text)) :: out
      integer :: k, c
      out = text
      do k = 1, len(text)
         c = iachar(text(k:k))
         if (c >= iachar('A') .and. c <= iachar('Z')) out(k:k) = achar(c + 32)
      end do
   end function lower_case

   function snippet(text, pos) result(out)
      character(len=*), intent(in) :: text
      integer, intent(in) :: pos
      character(len=:), allocatable :: out
      integer :: last
      last = pos
      do while (last < len(text) .and. last < pos + 20)
         if (text(last + 1:last + 1) == newline) exit
         last = last + 1
      end do
      out = text(pos:last)
   end function snippet

end module options
